/* h5digest FILE: one line per dataset of an HDF5 file, in name order:
 *   path  class  dims  fnv1a64-of-the-native-bytes
 * so that two files with the same numbers give the same text, whatever
 * HDF5 stores around them (object headers, free space, timestamps).
 * Variable-length strings are listed without a hash (they hold pointers).
 * Used by the bitwise tests (run_case.sh). */
#include <hdf5.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static uint64_t fnv1a(const unsigned char *p, size_t n) {
  uint64_t h = 1469598103934665603ULL;
  for (size_t i = 0; i < n; i++) {
    h ^= p[i];
    h *= 1099511628211ULL;
  }
  return h;
}

static herr_t visit(hid_t root, const char *name, const H5O_info_t *info, void *ud) {
  (void)ud;
  if (info->type != H5O_TYPE_DATASET) return 0;
  hid_t d = H5Dopen2(root, name, H5P_DEFAULT);
  hid_t ft = H5Dget_type(d), sp = H5Dget_space(d);
  hid_t mt = H5Tget_native_type(ft, H5T_DIR_ASCEND);
  int rank = H5Sget_simple_extent_ndims(sp);
  hsize_t dims[32] = {0};
  H5Sget_simple_extent_dims(sp, dims, NULL);
  hssize_t npts = H5Sget_simple_extent_npoints(sp);
  printf("/%s %d [", name, (int)H5Tget_class(ft));
  for (int r = 0; r < rank; r++)
    printf(r ? ",%llu" : "%llu", (unsigned long long)dims[r]);
  printf("]");
  if (H5Tis_variable_str(ft) > 0) {
    printf(" vlen-string\n");
  } else {
    size_t n = (size_t)npts * H5Tget_size(mt);
    unsigned char *buf = malloc(n ? n : 1);
    if (!buf || (n && H5Dread(d, mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0)) {
      printf(" unreadable\n");
    } else {
      printf(" %016llx\n", (unsigned long long)fnv1a(buf, n));
    }
    free(buf);
  }
  H5Tclose(mt);
  H5Tclose(ft);
  H5Sclose(sp);
  H5Dclose(d);
  return 0;
}

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: h5digest FILE.h5\n");
    return 2;
  }
  hid_t f = H5Fopen(argv[1], H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) {
    fprintf(stderr, "h5digest: cannot open %s\n", argv[1]);
    return 1;
  }
  herr_t rc = H5Ovisit2(f, H5_INDEX_NAME, H5_ITER_INC, visit, NULL, H5O_INFO_BASIC);
  H5Fclose(f);
  return rc < 0 ? 1 : 0;
}
