// Colour maps for the field-slice viewer: a 256-entry viridis table and the
// helpers that turn a float32 slice into RGBA pixels and draw a colour bar.
//
// Viridis is by Nathaniel J. Smith, Stefan van der Walt and Eric Firing,
// released under CC0 (public domain dedication); the table below is the
// matplotlib _viridis_data rounded to 8 bits per channel (#440154 ... #fde725).
//
// Pure functions, no DOM: node --test covers them (web/test/colormap.test.mjs).

const VIRIDIS_HEX =
  '44015444025645045745055946075a46085c460a5d460b5e470d60470e61471063471164471365481467481668481769' +
  '48186a481a6c481b6d481c6e481d6f481f70482071482173482374482475482576482677482878482979472a7a472c7a' +
  '472d7b472e7c472f7d46307e46327e46337f463480453581453781453882443983443a83443b84433d84433e85423f85' +
  '4240864241864142874144874045884046883f47883f48893e49893e4a893e4c8a3d4d8a3d4e8a3c4f8a3c508b3b518b' +
  '3b528b3a538b3a548c39558c39568c38588c38598c375a8c375b8d365c8d365d8d355e8d355f8d34608d34618d33628d' +
  '33638d32648e32658e31668e31678e31688e30698e306a8e2f6b8e2f6c8e2e6d8e2e6e8e2e6f8e2d708e2d718e2c718e' +
  '2c728e2c738e2b748e2b758e2a768e2a778e2a788e29798e297a8e297b8e287c8e287d8e277e8e277f8e27808e26818e' +
  '26828e26828e25838e25848e25858e24868e24878e23888e23898e238a8d228b8d228c8d228d8d218e8d218f8d21908d' +
  '21918c20928c20928c20938c1f948c1f958b1f968b1f978b1f988b1f998a1f9a8a1e9b8a1e9c891e9d891f9e891f9f88' +
  '1fa0881fa1881fa1871fa28720a38620a48621a58521a68522a78522a88423a98324aa8325ab8225ac8226ad8127ad81' +
  '28ae8029af7f2ab07f2cb17e2db27d2eb37c2fb47c31b57b32b67a34b67935b77937b87838b9773aba763bbb753dbc74' +
  '3fbc7340bd7242be7144bf7046c06f48c16e4ac16d4cc26c4ec36b50c46a52c56954c56856c66758c7655ac8645cc863' +
  '5ec96260ca6063cb5f65cb5e67cc5c69cd5b6ccd5a6ece5870cf5773d05675d05477d1537ad1517cd2507fd34e81d34d' +
  '84d44b86d54989d5488bd6468ed64590d74393d74195d84098d83e9bd93c9dd93ba0da39a2da37a5db36a8db34aadc32' +
  'addc30b0dd2fb2dd2db5de2bb8de29bade28bddf26c0df25c2df23c5e021c8e020cae11fcde11dd0e11cd2e21bd5e21a' +
  'd8e219dae319dde318dfe318e2e418e5e419e7e419eae51aece51befe51cf1e51df4e61ef6e620f8e621fbe723fde725';

function decodeHexTable(hex) {
  const out = new Uint8Array(hex.length / 2);
  for (let i = 0; i < out.length; i++) out[i] = parseInt(hex.substr(2 * i, 2), 16);
  return out;
}

/** 256 x RGB, Uint8Array of length 768. */
export const VIRIDIS = decodeHexTable(VIRIDIS_HEX);

/** Colour used for NaN / infinite samples (mid grey, opaque). */
export const NAN_RGB = [128, 128, 128];

/**
 * A usable [lo, hi] range for mapping: finite, lo < hi.  A constant field
 * (lo == hi) gets a symmetric pad so it maps to the middle of the table.
 */
export function safeRange(lo, hi) {
  let a = Number(lo), b = Number(hi);
  if (!Number.isFinite(a) && !Number.isFinite(b)) return [0, 1];
  if (!Number.isFinite(a)) a = b;
  if (!Number.isFinite(b)) b = a;
  if (a > b) [a, b] = [b, a];
  if (a === b) {
    const pad = a === 0 ? 1 : Math.abs(a) * 1e-6;
    return [a - pad, b + pad];
  }
  return [a, b];
}

/** Min and max of the finite entries of an array (NaN/Inf skipped); null if none. */
export function finiteExtent(values) {
  let lo = Infinity, hi = -Infinity;
  for (let i = 0; i < values.length; i++) {
    const v = values[i];
    if (v === v && v !== Infinity && v !== -Infinity) {   // finite, without a call per sample
      if (v < lo) lo = v;
      if (v > hi) hi = v;
    }
  }
  return lo === Infinity ? null : [lo, hi];
}

/** Table index 0..255 for value v on [lo, hi] (clamped); -1 for non-finite v. */
export function lutIndex(v, lo, hi) {
  if (!Number.isFinite(v)) return -1;
  const t = (v - lo) / (hi - lo);
  if (!(t > 0)) return 0;
  if (t >= 1) return 255;
  return Math.min(255, Math.floor(t * 256));
}

/** [r, g, b] (0..255) for t in [0, 1] (clamped). */
export function colorAt(t, lut = VIRIDIS) {
  const i = lutIndex(t, 0, 1);
  if (i < 0) return NAN_RGB.slice();
  return [lut[3 * i], lut[3 * i + 1], lut[3 * i + 2]];
}

/** CSS colour string for t in [0, 1]. */
export function cssColorAt(t, lut = VIRIDIS) {
  const [r, g, b] = colorAt(t, lut);
  return `rgb(${r}, ${g}, ${b})`;
}

/**
 * Map a row-major rows x cols slice to RGBA pixels.
 *   values: Float32Array (or any array) of rows*cols samples, row r at r*cols
 *   lo, hi: the value range mapped onto the table ends
 *   opts.flipY (default true): draw row 0 at the bottom, so the row axis
 *     points up as in a physics plot
 *   opts.out: a Uint8ClampedArray of rows*cols*4 to fill (e.g. ImageData.data)
 * Returns the RGBA array.
 */
export function sliceToRGBA(values, rows, cols, lo, hi, opts = {}) {
  const flipY = opts.flipY !== false;
  const lut = opts.lut || VIRIDIS;
  const n = rows * cols;
  if (values.length < n) throw new RangeError(`slice has ${values.length} values, shape needs ${n}`);
  const out = opts.out || new Uint8ClampedArray(n * 4);
  const [a, b] = safeRange(lo, hi);
  for (let r = 0; r < rows; r++) {
    const py = flipY ? rows - 1 - r : r;
    for (let c = 0; c < cols; c++) {
      const i = lutIndex(values[r * cols + c], a, b);
      const p = 4 * (py * cols + c);
      if (i < 0) {
        out[p] = NAN_RGB[0]; out[p + 1] = NAN_RGB[1]; out[p + 2] = NAN_RGB[2];
      } else {
        out[p] = lut[3 * i]; out[p + 1] = lut[3 * i + 1]; out[p + 2] = lut[3 * i + 2];
      }
      out[p + 3] = 255;
    }
  }
  return out;
}

/**
 * RGBA pixels for a vertical colour bar width x height, the maximum at the top.
 */
export function colorbarRGBA(width, height, lut = VIRIDIS) {
  const out = new Uint8ClampedArray(width * height * 4);
  for (let y = 0; y < height; y++) {
    const t = height > 1 ? 1 - y / (height - 1) : 0.5;
    const [r, g, b] = colorAt(t, lut);
    for (let x = 0; x < width; x++) {
      const p = 4 * (y * width + x);
      out[p] = r; out[p + 1] = g; out[p + 2] = b; out[p + 3] = 255;
    }
  }
  return out;
}

/** Tick values for a colour bar: lo, (mid), hi. */
export function colorbarTicks(lo, hi, count = 3) {
  const [a, b] = safeRange(lo, hi);
  if (count < 2) return [a];
  const ticks = [];
  for (let k = 0; k < count; k++) ticks.push(a + (b - a) * k / (count - 1));
  return ticks;
}

// ---- diverging map for signed fields -----------------------------------------
//
// Moreland's "cool to warm" diverging map (K. Moreland, "Diverging Color Maps
// for Scientific Visualization", ISVC 2009), from its published control colours
// #3b4cc0 (0), #8db0fe (1/4), #dddddd (1/2), #f49a7b (3/4), #b40426 (1),
// interpolated linearly in RGB between them.  Zero maps to the light grey
// middle, so the sign of a value reads at a glance.

const COOLWARM_STOPS = [[0, 0x3b, 0x4c, 0xc0], [0.25, 0x8d, 0xb0, 0xfe], [0.5, 0xdd, 0xdd, 0xdd], [0.75, 0xf4, 0x9a, 0x7b], [1, 0xb4, 0x04, 0x26]];

function tableFromStops(stops) {
  const out = new Uint8Array(768);
  for (let i = 0; i < 256; i++) {
    const t = i / 255;
    let k = 0;
    while (k < stops.length - 2 && t > stops[k + 1][0]) k++;
    const [t0, r0, g0, b0] = stops[k], [t1, r1, g1, b1] = stops[k + 1];
    const f = (t - t0) / (t1 - t0);
    out[3 * i] = Math.round(r0 + f * (r1 - r0));
    out[3 * i + 1] = Math.round(g0 + f * (g1 - g0));
    out[3 * i + 2] = Math.round(b0 + f * (b1 - b0));
  }
  return out;
}

/** 256 x RGB, the diverging table (blue < 0 < red). */
export const COOLWARM = tableFromStops(COOLWARM_STOPS);

/**
 * The colour map and range for a slice: signed fields get the diverging map on
 * [-m, m] with m = max(|lo|, |hi|), so that 0 sits in the middle; magnitudes
 * and densities get viridis on [lo, hi].
 */
export function mapFor(signed, lo, hi) {
  if (!signed) return { lut: VIRIDIS, lo, hi, name: 'viridis' };
  const m = Math.max(Math.abs(Number(lo)) || 0, Math.abs(Number(hi)) || 0) || 1;
  return { lut: COOLWARM, lo: -m, hi: m, name: 'coolwarm' };
}

/**
 * Resample a rows x cols slice by an integer factor with bilinear
 * interpolation between the grid nodes (node centres at pixel (c + 1/2) s);
 * beyond the outermost nodes the edge value is held.  Returns a Float32Array
 * of (rows s) x (cols s), row-major, row 0 first as the input.
 */
export function resampleBilinear(values, rows, cols, s) {
  const R = rows * s, C = cols * s;
  const out = new Float32Array(R * C);
  const clamp = (v, n) => (v < 0 ? 0 : v > n - 1 ? n - 1 : v);
  for (let y = 0; y < R; y++) {
    const fy = clamp((y + 0.5) / s - 0.5, rows);
    const r0 = Math.floor(fy), r1 = Math.min(rows - 1, r0 + 1), wy = fy - r0;
    for (let x = 0; x < C; x++) {
      const fx = clamp((x + 0.5) / s - 0.5, cols);
      const c0 = Math.floor(fx), c1 = Math.min(cols - 1, c0 + 1), wx = fx - c0;
      const a = values[r0 * cols + c0], b = values[r0 * cols + c1];
      const c = values[r1 * cols + c0], d = values[r1 * cols + c1];
      out[y * C + x] = (1 - wy) * ((1 - wx) * a + wx * b) + wy * ((1 - wx) * c + wx * d);
    }
  }
  return out;
}
