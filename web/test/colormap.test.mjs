import test from 'node:test';
import assert from 'node:assert/strict';
import { VIRIDIS, colorAt, cssColorAt, lutIndex, safeRange, finiteExtent, sliceToRGBA, colorbarRGBA, colorbarTicks, NAN_RGB } from '../js/colormap.js';

const hex = (rgb) => '#' + rgb.map((v) => v.toString(16).padStart(2, '0')).join('');

test('the viridis table: 256 entries with the published anchors', () => {
  assert.equal(VIRIDIS.length, 768);
  assert.equal(hex(colorAt(0)), '#440154');
  assert.equal(hex(colorAt(0.5)), '#21918c');
  assert.equal(hex(colorAt(1)), '#fde725');
  assert.equal(hex([VIRIDIS[3 * 64], VIRIDIS[3 * 64 + 1], VIRIDIS[3 * 64 + 2]]), '#3b528b');
  assert.equal(hex([VIRIDIS[3 * 192], VIRIDIS[3 * 192 + 1], VIRIDIS[3 * 192 + 2]]), '#5ec962');
  assert.equal(cssColorAt(1), 'rgb(253, 231, 37)');
  // Ordered dark to light: luma rises along the table (checked every 8 entries;
  // 8-bit rounding makes neighbours tie now and then).
  const luma = (i) => 0.2126 * VIRIDIS[3 * i] + 0.7152 * VIRIDIS[3 * i + 1] + 0.0722 * VIRIDIS[3 * i + 2];
  for (let i = 8; i < 256; i += 8) assert.ok(luma(i) > luma(i - 8), `luma rises at ${i}`);
});

test('lutIndex clamps and treats non-finite values apart', () => {
  assert.equal(lutIndex(0, 0, 1), 0);
  assert.equal(lutIndex(1, 0, 1), 255);
  assert.equal(lutIndex(-5, 0, 1), 0);
  assert.equal(lutIndex(5, 0, 1), 255);
  assert.equal(lutIndex(0.5, 0, 1), 128);
  assert.equal(lutIndex(0.999, 0, 1), 255);
  assert.equal(lutIndex(NaN, 0, 1), -1);
  assert.equal(lutIndex(Infinity, 0, 1), -1);
  assert.equal(lutIndex(3, 2, 4), 128);
  assert.deepEqual(colorAt(NaN), NAN_RGB);
});

test('safeRange and finiteExtent', () => {
  assert.deepEqual(safeRange(0, 1), [0, 1]);
  assert.deepEqual(safeRange(1, 0), [0, 1]);
  assert.deepEqual(safeRange(0, 0), [-1, 1]);
  const [a, b] = safeRange(5, 5);
  assert.ok(a < 5 && b > 5);
  const [c, d] = safeRange(NaN, 3);
  assert.ok(c < 3 && d > 3 && d - c < 1e-4);
  assert.deepEqual(safeRange(NaN, NaN), [0, 1]);
  assert.deepEqual(finiteExtent([3, NaN, -1, 2]), [-1, 3]);
  assert.deepEqual(finiteExtent(new Float32Array([Infinity, 2, -Infinity, 1])), [1, 2]);
  assert.equal(finiteExtent([NaN, NaN]), null);
  assert.equal(finiteExtent([]), null);
});

test('sliceToRGBA maps the range onto the table ends, row 0 at the bottom', () => {
  // 2 rows x 3 cols: row 0 = [0, 0.5, 1], row 1 = [NaN, -1, 2]
  const v = new Float32Array([0, 0.5, 1, NaN, -1, 2]);
  const px = sliceToRGBA(v, 2, 3, 0, 1);
  assert.equal(px.length, 24);
  const at = (x, y) => hex([px[4 * (y * 3 + x)], px[4 * (y * 3 + x) + 1], px[4 * (y * 3 + x) + 2]]);
  // Canvas row 1 (bottom) holds data row 0.
  assert.equal(at(0, 1), '#440154');
  assert.equal(at(1, 1), '#21918c');
  assert.equal(at(2, 1), '#fde725');
  assert.equal(at(0, 0), hex(NAN_RGB));
  assert.equal(at(1, 0), '#440154', 'below the range clamps to the low end');
  assert.equal(at(2, 0), '#fde725');
  for (let k = 3; k < 24; k += 4) assert.equal(px[k], 255, 'opaque');
  const top = sliceToRGBA(v, 2, 3, 0, 1, { flipY: false });
  assert.equal(hex([top[0], top[1], top[2]]), '#440154');
  // Writing into a given buffer; a constant field maps to the middle.
  const out = new Uint8ClampedArray(4);
  assert.equal(sliceToRGBA([7], 1, 1, 7, 7, { out }), out);
  assert.equal(hex([out[0], out[1], out[2]]), '#21918c');
  assert.throws(() => sliceToRGBA([1, 2], 2, 2, 0, 1), RangeError);
});

test('colour bar: maximum at the top, a full gradient, ticks', () => {
  const px = colorbarRGBA(2, 256);
  assert.equal(px.length, 2 * 256 * 4);
  assert.equal(hex([px[0], px[1], px[2]]), '#fde725');
  const last = 4 * (255 * 2);
  assert.equal(hex([px[last], px[last + 1], px[last + 2]]), '#440154');
  assert.equal(hex([px[4], px[5], px[6]]), '#fde725', 'each row is one colour');
  const rows = new Set();
  for (let y = 0; y < 256; y++) rows.add(px[8 * y] << 16 | px[8 * y + 1] << 8 | px[8 * y + 2]);
  assert.ok(rows.size > 200);
  assert.deepEqual(colorbarTicks(0, 2), [0, 1, 2]);
  assert.deepEqual(colorbarTicks(-1, 1, 5), [-1, -0.5, 0, 0.5, 1]);
});
