import test from 'node:test';
import assert from 'node:assert/strict';
import {
  parsePointer, formatPointer, parseWithPositions, locatePointer, placeErrors, offsetToLineCol, lineStartOffset,
  errorsByLine, JsonSyntaxError,
} from '../js/pointer.js';
import { highlightLines, badLines } from '../js/highlight.js';

const SPEC = JSON.stringify({
  schema: 'spflow/job/1', name: 'shear', mode: 'shear', mesh: { n: [64, 7, 64] }, shear: { rate: 0.01 },
  particles: { radius: 4, xi: 1, species: [{ count: 288 }, { count: -1, charge: 2 }], init: { type: 'fcc' } },
  'a/b': { 'c~d': true }, steps: 20000, output: { every: 500, formats: ['hdf5', 'vtk'] },
}, null, 2);

const at = (text, pointer) => { const r = locatePointer(text, pointer); return text.slice(r.start, r.end); };

test('pointer tokens: escapes and the fragment form', () => {
  assert.deepEqual(parsePointer(''), []);
  assert.deepEqual(parsePointer('/particles/species/0/count'), ['particles', 'species', '0', 'count']);
  assert.deepEqual(parsePointer('/a~1b/c~0d'), ['a/b', 'c~d']);
  assert.deepEqual(parsePointer('/~01'), ['~1'], '~01 is "~1", not "/"');
  assert.deepEqual(parsePointer('#/a%20b'), ['a b']);
  assert.deepEqual(parsePointer('/'), ['']);
  assert.throws(() => parsePointer('mesh'));
  assert.equal(formatPointer(['a/b', 'c~d', 0]), '/a~1b/c~0d/0');
});

test('positions of members, array items and the root', () => {
  assert.equal(at(SPEC, '/mesh/n/1'), '7');
  assert.equal(at(SPEC, '/particles/species/1/count'), '"count": -1');
  assert.equal(at(SPEC, '/shear/rate'), '"rate": 0.01');
  assert.equal(at(SPEC, '/output/formats/1'), '"vtk"');
  assert.equal(at(SPEC, '/a~1b/c~0d'), '"c~d": true');
  assert.equal(at(SPEC, ''), SPEC);
  const r = locatePointer(SPEC, '/mesh/n/1');
  assert.equal(r.exact, true);
  const lines = SPEC.split('\n');
  assert.equal(lines[r.line - 1].trim(), '7,');
  assert.equal(lines[r.line - 1][r.col - 1], '7');
  const m = locatePointer(SPEC, '/mesh');
  assert.ok(m.endLine > m.line, 'a multi-line value knows where it ends');
});

test('absent members resolve to the nearest present ancestor', () => {
  const r = locatePointer(SPEC, '/particles/species/0/mass_ratio');
  assert.equal(r.exact, false);
  assert.equal(r.found, '/particles/species/0');
  assert.equal(r.missing, 'mass_ratio');
  assert.equal(SPEC.slice(r.start, r.end), '{', 'an array item has no key: its opening brace');
  const s = locatePointer(SPEC, '/electrolyte/field/E');
  assert.equal(s.found, '');
  assert.equal(s.missing, 'electrolyte');
  assert.equal(s.line, 1);
  const t = locatePointer(SPEC, '/particles/init/iterations');
  assert.equal(SPEC.slice(t.start, t.end), '"init"', 'a member: its key');
  assert.equal(locatePointer(SPEC, '/output/formats/9').found, '/output/formats');
  assert.equal(locatePointer(SPEC, '/output/formats/-').found, '/output/formats');
  assert.equal(locatePointer(SPEC, 'garbage').found, '', 'a malformed pointer points at the document');
});

test('compact, unusual and unicode text', () => {
  const text = '{"a":[1,{"b":"x\\"y"}],"é":{"k":null},"n":-1.5e3}';
  assert.equal(at(text, '/a/1/b'), '"b":"x\\"y"');
  assert.equal(at(text, '/é/k'), '"k":null');
  assert.equal(at(text, '/n'), '"n":-1.5e3');
  const p = parseWithPositions(text);
  assert.deepEqual(p.value, JSON.parse(text));
  assert.deepEqual(p.nodes.get('/a').children, ['0', '1']);
  // Escaped keys are compared unescaped, as the daemon names them.
  assert.equal(at('{"a\\u0062":1}', '/ab'), '"a\\u0062":1');
});

test('duplicate keys keep the first occurrence and are listed', () => {
  const text = '{"steps": 1, "mesh": {"n": [8,8,8]}, "steps": 2}';
  const p = parseWithPositions(text);
  assert.equal(p.duplicates.length, 1);
  assert.equal(p.duplicates[0].pointer, '/steps');
  assert.equal(at(text, '/steps'), '"steps": 1');
  const t2 = '{"m": {"a": 1}, "m": {"a": 2, "b": 3}}';
  assert.equal(at(t2, '/m/a'), '"a": 1', 'the duplicate value does not overwrite the first one');
  assert.equal(locatePointer(t2, '/m/b').exact, false);
});

test('syntax errors carry their offset', () => {
  const cases = [['{"a": 1,}', 8], ['{"a" 1}', 5], ['[1, 2', 5], ['{"a": tru}', 6], ['{"a": 01}', 7], ['{"a": "x\n"}', 8], ['', 0], ['{} x', 3], ['{"a": 1', 7]];
  for (const [text, off] of cases) {
    assert.throws(() => parseWithPositions(text), (e) => e instanceof JsonSyntaxError && e.offset === off, JSON.stringify(text));
  }
});

test('line/column helpers', () => {
  const t = 'ab\ncd\n\nef';
  assert.deepEqual(offsetToLineCol(t, 0), { line: 1, col: 1 });
  assert.deepEqual(offsetToLineCol(t, 3), { line: 2, col: 1 });
  assert.deepEqual(offsetToLineCol(t, 7), { line: 4, col: 1 });
  assert.deepEqual(offsetToLineCol(t, 99), { line: 4, col: 3 });
  assert.equal(lineStartOffset(t, 2), 3);
  assert.equal(lineStartOffset(t, 4), 7);
});

test('placeErrors: a 422 problem document onto the text, in document order', () => {
  const errors = [
    { pointer: '/particles/species/1/count', rule: 'range', detail: 'must be an integer >= 0 (got -1)' },
    { pointer: '/mesh/n/1', detail: 'must be an even integer in [8, 1024] (got 7)' },
    { pointer: '/electrolyte', detail: 'not allowed in mode shear' },
    { detail: 'no pointer at all' },
  ];
  const placed = placeErrors(SPEC, errors);
  assert.deepEqual(placed.map((e) => e.pointer), ['', '/electrolyte', '/mesh/n/1', '/particles/species/1/count']);
  const n = placed.find((e) => e.pointer === '/mesh/n/1');
  assert.equal(n.detail, errors[1].detail);
  assert.equal(SPEC.split('\n')[n.line - 1].trim(), '7,');
  const byLine = errorsByLine(placed);
  assert.equal(byLine.get(1).length, 2, 'document-level errors sit on line 1');
  // Unparsable text: still listed, on line 1.
  const broken = placeErrors('{"a": ', errors.slice(0, 1));
  assert.equal(broken[0].line, 1);
  assert.equal(broken[0].exact, false);
  assert.deepEqual(placeErrors(SPEC, null), []);
});

test('highlightLines: marks on the field, the message at the end of its line', () => {
  const placed = placeErrors(SPEC, [
    { pointer: '/mesh/n/1', detail: 'odd' },
    { pointer: '/particles/species/1/count', detail: 'negative' },
    { pointer: '/particles/species/1/radius', detail: 'missing radius' },
  ]);
  const lines = highlightLines(SPEC, placed);
  assert.equal(lines.length, SPEC.split('\n').length);
  // Rebuilding the text from the pieces gives back the text exactly (so the backdrop lines up).
  assert.equal(lines.map((l) => l.pieces.map((p) => p.text).join('')).join('\n'), SPEC);
  const n = placed[0];
  const ln = lines[n.line - 1];
  assert.deepEqual(ln.pieces.filter((p) => p.mark).map((p) => [p.text, p.mark]), [['7', 'exact']]);
  assert.deepEqual(ln.notes, ['odd']);
  const sp = lines[placed.find((e) => e.detail === 'missing radius').line - 1];
  assert.ok(sp.notes.includes('missing radius (at "radius", not in the text)'));
  assert.equal(sp.pieces.find((p) => p.mark).mark, 'inexact');
  assert.deepEqual([...badLines(placed)].sort((a, b) => a - b), [...new Set(placed.map((e) => e.line))].sort((a, b) => a - b));
  // Multi-line values are marked on their first line only; overlapping marks merge.
  const obj = highlightLines(SPEC, placeErrors(SPEC, [{ pointer: '/shear', detail: 'a' }, { pointer: '/shear', detail: 'b' }]));
  const first = obj.find((l) => l.notes.length);
  assert.deepEqual(first.notes, ['a', 'b']);
  assert.equal(first.pieces.filter((p) => p.mark).length, 1);
  assert.equal(first.pieces.find((p) => p.mark).text, '"shear": {');
  assert.equal(obj.filter((l) => l.pieces.some((p) => p.mark)).length, 1);
});
