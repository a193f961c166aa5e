/* mkh5 OUT.h5: writes a small result.h5 in the engine's layout for the
 * daemon's slice/particles tests (the fake engine cannot write HDF5).
 *
 * Grid nz=4, ny=6, nx=8 (not a cube, so axis mix-ups show), snapshots at
 * steps 10 and 20 (time = step/2).  phi(z,y,x) = x + 10 y + 100 z + step;
 * u = (1, 2, 2) * (step/10) everywhere (|u| = 3 step/10).  Three particles
 * at (1,2,3)+frame, radii 1.5, 2.5, 3.5. */
#include <stdio.h>
#include <stdlib.h>

#include <hdf5.h>

enum { NZ = 4, NY = 6, NX = 8, NP = 3 };

static void write(hid_t loc, const char *name, hid_t type, int nd, const hsize_t *dims,
                  const void *data) {
  hid_t sp = H5Screate_simple(nd, dims, NULL);
  hid_t d = H5Dcreate2(loc, name, type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(d,
           type == H5T_IEEE_F32LE  ? H5T_NATIVE_FLOAT
           : type == H5T_STD_I64LE ? H5T_NATIVE_INT64
                                   : H5T_NATIVE_DOUBLE,
           H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(d);
  H5Sclose(sp);
}

int main(int argc, char **argv) {
  if (argc != 2) return 2;
  hid_t f = H5Fcreate(argv[1], H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) return 1;
  hid_t fields = H5Gcreate2(f, "/fields", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hid_t index = H5Gcreate2(f, "/fields/index", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  int64_t steps[2] = {10, 20};
  double times[2] = {5, 10};
  hsize_t two = 2;
  write(index, "step", H5T_STD_I64LE, 1, &two, steps);
  write(index, "time", H5T_IEEE_F64LE, 1, &two, times);
  static float phi[NZ][NY][NX], u[NZ][NY][NX][3];
  for (int s = 0; s < 2; s++) {
    char g[64];
    snprintf(g, sizeof g, "/fields/step_%08lld", (long long)steps[s]);
    hid_t grp = H5Gcreate2(f, g, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    for (int z = 0; z < NZ; z++)
      for (int y = 0; y < NY; y++)
        for (int x = 0; x < NX; x++) {
          phi[z][y][x] = (float)(x + 10 * y + 100 * z + steps[s]);
          float k = (float)steps[s] / 10.0f;
          u[z][y][x][0] = 1 * k;
          u[z][y][x][1] = 2 * k;
          u[z][y][x][2] = 2 * k;
        }
    hsize_t d3[3] = {NZ, NY, NX}, d4[4] = {NZ, NY, NX, 3};
    write(grp, "phi", H5T_IEEE_F32LE, 3, d3, phi);
    write(grp, "u", H5T_IEEE_F32LE, 4, d4, u);
    H5Gclose(grp);
  }
  hid_t parts = H5Gcreate2(f, "/particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hid_t col = H5Gcreate2(parts, "colloids", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  hid_t pos = H5Gcreate2(col, "position", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  double p[2][NP][3];
  for (int s = 0; s < 2; s++)
    for (int i = 0; i < NP; i++)
      for (int c = 0; c < 3; c++)
        p[s][i][c] = 1 + c + i + s;
  hsize_t pd[3] = {2, NP, 3}, np = NP;
  write(pos, "value", H5T_IEEE_F64LE, 3, pd, p);
  write(pos, "step", H5T_STD_I64LE, 1, &two, steps);
  write(pos, "time", H5T_IEEE_F64LE, 1, &two, times);
  double radius[NP] = {1.5, 2.5, 3.5};
  write(col, "radius", H5T_IEEE_F64LE, 1, &np, radius);
  int64_t species[NP] = {0, 1, 1};
  write(col, "species", H5T_STD_I64LE, 1, &np, species);
  hid_t box = H5Gcreate2(col, "box", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  double edges[3] = {NX, NY, NZ};
  hsize_t three = 3;
  write(box, "edges", H5T_IEEE_F64LE, 1, &three, edges);
  H5Gclose(box);
  H5Gclose(pos);
  H5Gclose(col);
  H5Gclose(parts);
  H5Gclose(index);
  H5Gclose(fields);
  H5Fclose(f);
  return 0;
}
