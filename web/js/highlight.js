// Layout of the validation errors over the edited JSON text: which characters
// of which line to mark, and which messages to print at the end of the line.
// The submit view's editor (editor.js) turns these pieces into CodeMirror
// decorations, so each message sits on its field's line.
//
// Pure, no DOM (web/test/pointer.test.mjs covers it with the pointer mapping).

/**
 * text:   the edited JSON
 * placed: the output of pointer.js placeErrors(text, errors)
 * Returns one entry per line: {line, pieces: [{text, mark: null|'exact'|'inexact'}], notes: [detail]}
 * A mark never spans lines: a multi-line value is marked on its first line.
 */
export function highlightLines(text, placed) {
  const src = String(text);
  const lines = src.split('\n');
  const starts = [];
  let off = 0;
  for (const l of lines) { starts.push(off); off += l.length + 1; }
  const ranges = lines.map(() => []);
  const notes = lines.map(() => []);
  for (const e of placed || []) {
    const li = Math.min(Math.max(1, e.line || 1), lines.length) - 1;
    const ls = starts[li], le = ls + lines[li].length;
    let a = Math.max(ls, Math.min(e.start ?? ls, le));
    let b = Math.max(a, Math.min(e.end ?? a, le));
    if (b === a && le > a) b = a + 1;            // always mark at least one character
    if (b === a && le === ls) { a = ls; b = ls; } // empty line: nothing to mark, the note still shows
    if (b > a) ranges[li].push([a - ls, b - ls, e.exact ? 'exact' : 'inexact']);
    notes[li].push(e.detail + (e.exact ? '' : missingHint(e)));
  }
  return lines.map((l, li) => ({ line: li + 1, pieces: splitLine(l, ranges[li]), notes: notes[li] }));
}

function missingHint(e) {
  return e.missing !== undefined && e.missing !== null && e.missing !== '' ? ` (at "${e.missing}", not in the text)` : '';
}

/** Split one line into marked / unmarked pieces; overlapping ranges merge (exact wins). */
function splitLine(line, ranges) {
  if (!ranges.length) return [{ text: line, mark: null }];
  const r = ranges.slice().sort((x, y) => x[0] - y[0]);
  const merged = [];
  for (const [a, b, k] of r) {
    const last = merged[merged.length - 1];
    if (last && a <= last[1]) {
      last[1] = Math.max(last[1], b);
      if (k === 'exact') last[2] = 'exact';
    } else merged.push([a, b, k]);
  }
  const pieces = [];
  let pos = 0;
  for (const [a, b, k] of merged) {
    if (a > pos) pieces.push({ text: line.slice(pos, a), mark: null });
    pieces.push({ text: line.slice(a, b), mark: k });
    pos = b;
  }
  if (pos < line.length) pieces.push({ text: line.slice(pos), mark: null });
  return pieces;
}

/** 1-based line numbers that carry at least one error. */
export function badLines(placed) {
  return new Set((placed || []).map((e) => e.line || 1));
}
