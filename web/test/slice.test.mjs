import test from 'node:test';
import assert from 'node:assert/strict';
import {
  planeAxes, parseShape, decodeSlice, encodeSlice, minImage, sliceCircles, sliceFields, gridSize, boxSize, snapshotSteps, valueAtPixel,
} from '../js/slice.js';

test('plane axes follow server/API.md: z -> rows y, cols x; y -> rows z, cols x; x -> rows z, cols y', () => {
  assert.deepEqual(planeAxes('z'), { normal: 2, col: 0, row: 1 });
  assert.deepEqual(planeAxes('y'), { normal: 1, col: 0, row: 2 });
  assert.deepEqual(planeAxes('x'), { normal: 0, col: 1, row: 2 });
  assert.throws(() => planeAxes('w'), RangeError);
});

test('shape header', () => {
  assert.deepEqual(parseShape('64,32'), { rows: 64, cols: 32 });
  assert.deepEqual(parseShape(' 8 , 16 '), { rows: 8, cols: 16 });
  assert.deepEqual(parseShape('8x16'), { rows: 8, cols: 16 });
  for (const bad of [null, '', '8', '8,0', 'a,b', '8,16,2']) assert.equal(parseShape(bad), null, String(bad));
});

test('decodeSlice: little-endian float32 and the X- headers', () => {
  const vals = [0, 1.5, -2, 3.25, NaN, 1e-30];
  const buf = encodeSlice(vals);
  const bytes = new Uint8Array(buf);
  assert.deepEqual([...bytes.slice(4, 8)], [0x00, 0x00, 0xc0, 0x3f], '1.5 little-endian');
  const headers = { 'X-Shape': '2,3', 'X-Step': '500', 'X-Time': '0.25', 'X-Min': '-2', 'X-Max': '3.25' };
  const s = decodeSlice(buf, (n) => headers[n] ?? null);
  assert.equal(s.rows, 2); assert.equal(s.cols, 3);
  assert.equal(s.step, 500); assert.equal(s.time, 0.25);
  assert.equal(s.min, -2); assert.equal(s.max, 3.25);
  assert.equal(s.data[3], 3.25);
  assert.ok(Number.isNaN(s.data[4]));
  // Without X-Min/X-Max the finite extent of the data is used; a plain object of headers works too.
  const t = decodeSlice(buf, { 'X-Shape': '2,3' });
  assert.equal(t.min, -2); assert.equal(t.max, 3.25);
  assert.equal(t.step, null);
  assert.throws(() => decodeSlice(buf, { 'X-Shape': '2,2' }), /needs 16/);
  assert.throws(() => decodeSlice(buf, {}), /X-Shape/);
});

test('minimum image', () => {
  assert.equal(minImage(3, 10), 3);
  assert.equal(minImage(7, 10), -3);
  assert.equal(minImage(-7, 10), 3);
  assert.equal(minImage(5, 10), 5);
  assert.equal(minImage(-5, 10), 5);
  assert.equal(minImage(3, 0), 3);
});

test('sliceCircles: sections of spheres cut by the plane, in cell units, with periodic images', () => {
  const opts = { box: [32, 32, 32], n: [32, 32, 32], axis: 'z', index: 16 };
  // Centre in the plane: full radius. 3 units off a radius-5 sphere: radius 4. Farther than R: none.
  const c = sliceCircles([
    { r: [10, 20, 16], radius: 5 },
    { r: [10, 20, 19], radius: 5, species: 1 },
    { r: [10, 20, 22], radius: 5 },
  ], opts);
  assert.equal(c.length, 2);
  assert.deepEqual([c[0].cx, c[0].cy, c[0].r], [10.5, 20.5, 5]);
  assert.ok(Math.abs(c[1].r - 4) < 1e-12);
  assert.equal(c[1].species, 1);
  // Across the periodic boundary of the normal axis: z = 31 is 1 away from the plane z = 0.
  const w = sliceCircles([{ r: [5, 5, 31], radius: 2 }], { ...opts, index: 0 });
  assert.equal(w.length, 1);
  assert.ok(Math.abs(w[0].r - Math.sqrt(3)) < 1e-12);
  assert.equal(sliceCircles([{ r: [5, 5, 31], radius: 2 }], { ...opts, index: 0, periodic: false }).length, 0);
  // A circle over the edge of the slice gets its image on the other side.
  const e = sliceCircles([{ r: [1, 16, 16], radius: 4 }], opts);
  assert.deepEqual(e.map((k) => k.cx).sort((a, b) => a - b), [1.5, 33.5]);
  const corner = sliceCircles([{ r: [1, 1, 16], radius: 4 }], opts);
  assert.equal(corner.length, 4);
  // Other axes: x-normal plane has cols = y, rows = z; grid spacing 2.
  const x = sliceCircles([{ r: [8, 4, 12], radius: 3 }], { box: [32, 32, 32], n: [16, 16, 16], axis: 'x', index: 4 });
  assert.equal(x.length, 1);
  assert.deepEqual([x[0].cx, x[0].cy, x[0].r], [2.5, 6.5, 1.5]);
  assert.deepEqual(sliceCircles([{ r: [1, 1, 1], radius: 0 }, { radius: 2 }], opts), []);
  assert.deepEqual(sliceCircles(null, opts), []);
});

test('fields offered by a spec', () => {
  assert.deepEqual(sliceFields({ mode: 'navier_stokes' }).map((f) => f.value), ['phi', 'u']);
  assert.deepEqual(sliceFields({ mode: 'shear', output: { fields: ['velocity', 'pressure'] } }).map((f) => f.value), ['u', 'pressure']);
  assert.deepEqual(sliceFields({ mode: 'electrolyte', electrolyte: { salt: { debye_length: 4 } }, output: { fields: ['phi', 'potential', 'charge', 'ions'] } }).map((f) => f.value),
    ['phi', 'potential', 'charge', 'ion_0', 'ion_1']);
  assert.deepEqual(sliceFields({ mode: 'electrolyte', electrolyte: {}, output: { fields: ['ions'] } }).map((f) => f.value), ['ion_0']);
  assert.deepEqual(sliceFields({ mode: 'navier_stokes', output: { fields: ['charge'] } }).map((f) => f.value), ['phi'], 'never empty');
  assert.equal(sliceFields(null).find((f) => f.value === 'u').components, true);
});

test('grid, box, snapshots, pixel readout', () => {
  assert.deepEqual(gridSize({ mesh: { n: [64, 32, 16] } }), [64, 32, 16]);
  assert.deepEqual(gridSize({}), [8, 8, 8]);
  assert.deepEqual(boxSize({ mesh: { n: [64, 32, 16], dx: 0.5 } }), [32, 16, 8]);
  assert.deepEqual(snapshotSteps({ snapshots: [20, 10, 10] }, []), [10, 20]);
  assert.deepEqual(snapshotSteps({}, [{ name: 'a', step: 50 }, { name: 'result.h5', step: null }, { name: 'b', step: 0 }, { name: 'c', step: 50 }]), [0, 50]);
  assert.deepEqual(snapshotSteps(null, null), []);
  const s = { rows: 2, cols: 3, data: new Float32Array([1, 2, 3, 4, 5, 6]) };
  assert.deepEqual(valueAtPixel(s, 0.2, 0.1), { row: 1, col: 0, value: 4 }, 'the top of the canvas is the last row');
  assert.deepEqual(valueAtPixel(s, 2.9, 1.9), { row: 0, col: 2, value: 3 });
  assert.equal(valueAtPixel(s, 3, 0), null);
  assert.equal(valueAtPixel(s, -0.1, 0), null);
});
