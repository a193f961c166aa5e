// Field slices: decoding the daemon's float32 slice bodies, the geometry of
// the slice plane, and which particles cut it (drawn as circles).
//
// GET /api/v1/jobs/{id}/slice?field=&component=&axis=&index=&step= answers a
// row-major rows x cols float32 little-endian body with headers
//   X-Shape "rows,cols", X-Step, X-Time, X-Min, X-Max.
// For axis a the plane holds the other two axes; the later one runs along the
// rows, the earlier along the columns (z -> rows y, cols x; y -> rows z,
// cols x; x -> rows z, cols y).  The viewer draws row 0 at the bottom.
//
// Pure functions, no DOM: node --test covers them (web/test/slice.test.mjs).

export const AXES = ['x', 'y', 'z'];

/** The two in-plane axes of a slice normal to `axis`: {row, col, normal} as 0..2. */
export function planeAxes(axis) {
  const a = AXES.indexOf(axis);
  if (a < 0) throw new RangeError(`axis must be x, y or z, got ${axis}`);
  const rest = [0, 1, 2].filter((k) => k !== a);
  return { normal: a, col: rest[0], row: rest[1] };
}

/** Parse "rows,cols" (also "rows x cols"); null when malformed. */
export function parseShape(s) {
  if (!s) return null;
  const m = /^\s*(\d+)\s*[,x×]\s*(\d+)\s*$/.exec(String(s));
  if (!m) return null;
  const rows = Number(m[1]), cols = Number(m[2]);
  return rows > 0 && cols > 0 ? { rows, cols } : null;
}

function num(h) {
  if (h === null || h === undefined || h === '') return null;
  const v = Number(h);
  return Number.isFinite(v) ? v : null;
}

/**
 * Decode a slice body.
 *   buffer:  ArrayBuffer of rows*cols*4 bytes, little-endian float32
 *   headers: a getter (name) -> string|null, e.g. (n) => response.headers.get(n)
 * Returns {rows, cols, data: Float32Array, step, time, min, max}; min/max come
 * from X-Min/X-Max when present, otherwise from the data.  Throws on a size
 * mismatch or a missing shape.
 */
export function decodeSlice(buffer, headers) {
  const get = typeof headers === 'function' ? headers : (n) => (headers ? headers[n] ?? headers[n.toLowerCase()] ?? null : null);
  const shape = parseShape(get('X-Shape'));
  if (!shape) throw new Error(`slice without a valid X-Shape header (${get('X-Shape')})`);
  const n = shape.rows * shape.cols;
  if (buffer.byteLength !== 4 * n) {
    throw new Error(`slice body has ${buffer.byteLength} bytes, shape ${shape.rows}x${shape.cols} needs ${4 * n}`);
  }
  const data = new Float32Array(n);
  const dv = new DataView(buffer);
  for (let k = 0; k < n; k++) data[k] = dv.getFloat32(4 * k, true);
  let min = num(get('X-Min')), max = num(get('X-Max'));
  if (min === null || max === null) {
    let lo = Infinity, hi = -Infinity;
    for (let k = 0; k < n; k++) { const v = data[k]; if (Number.isFinite(v)) { if (v < lo) lo = v; if (v > hi) hi = v; } }
    if (min === null) min = lo === Infinity ? 0 : lo;
    if (max === null) max = hi === -Infinity ? 0 : hi;
  }
  return { ...shape, data, step: num(get('X-Step')), time: num(get('X-Time')), min, max };
}

/** Encode a slice (for the mock server and tests): Float32 LE bytes. */
export function encodeSlice(values) {
  const buf = new ArrayBuffer(values.length * 4);
  const dv = new DataView(buf);
  for (let k = 0; k < values.length; k++) dv.setFloat32(4 * k, values[k], true);
  return buf;
}

/** Signed periodic minimum-image distance d in (-L/2, L/2]. */
export function minImage(d, L) {
  if (!(L > 0)) return d;
  let x = d - L * Math.round(d / L);
  if (x <= -L / 2) x += L;
  return x;
}

/**
 * The circles where particle spheres cut the slice plane, in cell units of the
 * slice (column, row: the centre of cell (r, c) is at (c + 0.5, r + 0.5)).
 *   particles: [{r:[x,y,z], radius, species}]  (lengths in the spec's units)
 *   opts: {box:[Lx,Ly,Lz], n:[nx,ny,nz], axis:'x'|'y'|'z', index, periodic (true)}
 * The plane is at coordinate index*dx along the axis, dx = L/n per axis.
 * Returns [{cx, cy, r, species, i}] with periodic images included where a
 * circle crosses the slice edge.  cy counts rows upward from row 0.
 */
export function sliceCircles(particles, opts) {
  const { box, n, axis, index } = opts;
  const periodic = opts.periodic !== false;
  const { normal, row, col } = planeAxes(axis);
  const dx = [0, 1, 2].map((k) => box[k] / n[k]);
  const plane = index * dx[normal];
  const out = [];
  (particles || []).forEach((p, i) => {
    const R = Number(p.radius);
    if (!(R > 0) || !p.r) return;
    let d = p.r[normal] - plane;
    if (periodic) d = minImage(d, box[normal]);
    if (Math.abs(d) >= R) return;
    const rr = Math.sqrt(R * R - d * d);
    // In-plane centre in cells; r / dx is the cell index whose centre is at +0.5.
    const cx0 = p.r[col] / dx[col] + 0.5;
    const cy0 = p.r[row] / dx[row] + 0.5;
    const rc = rr / dx[col], rrow = rr / dx[row];
    const W = n[col], H = n[row];
    const xs = [cx0], ys = [cy0];
    if (periodic) {
      if (cx0 - rc < 0) xs.push(cx0 + W);
      if (cx0 + rc > W) xs.push(cx0 - W);
      if (cy0 - rrow < 0) ys.push(cy0 + H);
      if (cy0 + rrow > H) ys.push(cy0 - H);
    }
    for (const cx of xs) for (const cy of ys) {
      out.push({ cx, cy, r: rc, ry: rrow, species: p.species ?? 0, i });
    }
  });
  return out;
}

/**
 * The fields a job's slices can show, from its (resolved) spec:
 * [{value, label, components: bool}].  phi and velocity by default; pressure,
 * potential, charge and one ion_k per ion species as the spec's output.fields
 * and mode allow.
 */
export function sliceFields(spec) {
  const s = spec || {};
  const fields = (s.output && Array.isArray(s.output.fields)) ? s.output.fields : ['velocity', 'phi'];
  const out = [];
  if (fields.includes('phi')) out.push({ value: 'phi', label: 'φ (particle profile)', components: false });
  if (fields.includes('velocity')) out.push({ value: 'u', label: 'u (velocity)', components: true });
  if (fields.includes('pressure')) out.push({ value: 'pressure', label: 'pressure', components: false });
  if (s.mode === 'electrolyte') {
    if (fields.includes('potential')) out.push({ value: 'potential', label: 'potential ψ', components: false });
    if (fields.includes('charge')) out.push({ value: 'charge', label: 'charge density', components: false });
    if (fields.includes('ions')) {
      const e = s.electrolyte || {};
      const count = e.salt ? 2 : 1;         // salt: cation + anion; salt-free: the counter-ion
      for (let k = 0; k < count; k++) out.push({ value: `ion_${k}`, label: `ion species ${k}`, components: false });
    }
  }
  if (!out.length) out.push({ value: 'phi', label: 'φ (particle profile)', components: false });
  return out;
}

/** Component choices for a vector field. */
export const COMPONENTS = [
  { value: 'mag', label: '|u|' }, { value: '0', label: 'x' }, { value: '1', label: 'y' }, { value: '2', label: 'z' },
];

/** Grid size [nx, ny, nz] from a spec (defaults to 8^3 when absent). */
export function gridSize(spec) {
  const n = spec && spec.mesh && Array.isArray(spec.mesh.n) ? spec.mesh.n : null;
  return n && n.length === 3 ? n.map(Number) : [8, 8, 8];
}

/** Box lengths from a spec: n * dx. */
export function boxSize(spec) {
  const dx = spec && spec.mesh && Number(spec.mesh.dx) > 0 ? Number(spec.mesh.dx) : 1;
  return gridSize(spec).map((k) => k * dx);
}

/**
 * Snapshot steps of a job: job.snapshots when the daemon lists them, else
 * the distinct `step` values of the file manifest's snapshot entries.
 * Sorted ascending, unique.
 */
export function snapshotSteps(job, files) {
  let steps = [];
  if (job && Array.isArray(job.snapshots)) steps = job.snapshots.map(Number);
  else if (Array.isArray(files)) steps = files.filter((f) => f && f.step !== null && f.step !== undefined).map((f) => Number(f.step));
  return [...new Set(steps.filter(Number.isFinite))].sort((a, b) => a - b);
}

/** Value at a pixel of the drawn slice (x, y in cells, y counted from the top of the canvas). */
export function valueAtPixel(slice, x, y) {
  const c = Math.floor(x), rTop = Math.floor(y);
  if (c < 0 || c >= slice.cols || rTop < 0 || rTop >= slice.rows) return null;
  const r = slice.rows - 1 - rTop;
  return { row: r, col: c, value: slice.data[r * slice.cols + c] };
}

/** Physical coordinate of a position given in cells of the slice (node i at cell i + 1/2, x_i = i dx). */
export function cellToCoord(cells, dx) { return (cells - 0.5) * dx; }

/**
 * "Nice" tick values for a coordinate axis of n nodes spaced dx (0 ... (n-1) dx):
 * [{value, cell}] with cell = value/dx + 1/2, the position on the drawn slice.
 */
export function axisTicks(n, dx, maxTicks = 6) {
  const span = (n - 1) * dx;
  if (!(span > 0)) return [{ value: 0, cell: 0.5 }];
  const raw = span / Math.max(1, maxTicks - 1);
  const p = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw * 0.999) || 10 * p;
  const out = [];
  for (let v = 0; v <= span + 1e-9 * span; v += step) out.push({ value: Number(v.toPrecision(12)), cell: v / dx + 0.5 });
  return out;
}

/** The names of the two in-plane axes of a slice normal to `axis`: {col: 'x', row: 'y'}. */
export function planeAxisNames(axis) {
  const { col, row } = planeAxes(axis);
  return { col: AXES[col], row: AXES[row] };
}

/**
 * In-plane velocity arrows: one per `stride` x `stride` cells, at the cell
 * centres of the block's middle node.
 *   ucol, urow: Float32Array rows x cols, the velocity components along the
 *   slice's column and row axes.
 * Returns {arrows: [{cx, cy, vx, vy}] (cells, cy upward from row 0), vmax}.
 */
export function arrowField(ucol, urow, rows, cols, stride) {
  const s = Math.max(1, Math.round(stride));
  const arrows = [];
  let vmax = 0;
  for (let r = Math.floor(s / 2); r < rows; r += s) {
    for (let c = Math.floor(s / 2); c < cols; c += s) {
      const vx = ucol[r * cols + c], vy = urow[r * cols + c];
      if (!Number.isFinite(vx) || !Number.isFinite(vy)) continue;
      arrows.push({ cx: c + 0.5, cy: r + 0.5, vx, vy });
      vmax = Math.max(vmax, Math.hypot(vx, vy));
    }
  }
  return { arrows, vmax };
}
