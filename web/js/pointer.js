// JSON Pointer (RFC 6901) -> position in the JSON text the user is editing.
//
// The daemon reports each validation error as {pointer, detail}, e.g.
// {"pointer": "/particles/species/0/count", "detail": "must be an integer >= 0"}.
// To show the message next to its field we parse the edited text ourselves,
// recording where every key and value starts and ends, then look the pointer
// up.  A pointer to a member that is absent from the text (a missing required
// field) resolves to the nearest enclosing value that is present, with
// exact = false.
//
// Pure functions, no DOM: node --test covers them (web/test/pointer.test.mjs).

/** A syntax error in the edited text, with the offset where it was found. */
export class JsonSyntaxError extends Error {
  constructor(message, offset) {
    super(message);
    this.name = 'JsonSyntaxError';
    this.offset = offset;
  }
}

/** Split a pointer into unescaped reference tokens ("" -> []). */
export function parsePointer(pointer) {
  if (pointer === '' || pointer === undefined || pointer === null) return [];
  let p = String(pointer);
  if (p.startsWith('#')) p = decodeURIComponent(p.slice(1));   // URI fragment form
  if (p === '') return [];
  if (p[0] !== '/') throw new SyntaxError(`JSON pointer must start with "/": ${pointer}`);
  return p.slice(1).split('/').map((t) => t.replace(/~1/g, '/').replace(/~0/g, '~'));
}

/** Escape one token and join tokens into a pointer. */
export function escapeToken(t) { return String(t).replace(/~/g, '~0').replace(/\//g, '~1'); }
export function formatPointer(tokens) { return tokens.map((t) => '/' + escapeToken(t)).join(''); }

/**
 * Parse JSON text, recording positions.  Returns
 *   {value, nodes: Map pointer -> node}
 * where node = {kind: 'object'|'array'|'string'|'number'|'boolean'|'null',
 *               start, end,          // the value's extent, end exclusive
 *               keyStart, keyEnd,    // the member's key (object members only)
 *               children}            // member names / indices in order
 * Duplicate keys keep the first occurrence's position (cJSON's lookup returns
 * the first too) and are listed in `duplicates`.  Throws JsonSyntaxError.
 */
export function parseWithPositions(text) {
  const src = String(text);
  const nodes = new Map();
  const duplicates = [];
  let i = 0;

  const fail = (msg, at = i) => { throw new JsonSyntaxError(msg, Math.min(at, src.length)); };
  const ws = () => {
    while (i < src.length) {
      const c = src.charCodeAt(i);
      if (c === 32 || c === 9 || c === 10 || c === 13) i++;
      else break;
    }
  };

  function str() {
    const start = i;
    i++;                                     // opening quote
    let out = '';
    while (true) {
      if (i >= src.length) fail('unterminated string', start);
      const c = src[i];
      if (c === '"') { i++; return out; }
      if (c === '\\') {
        const e = src[i + 1];
        const map = { '"': '"', '\\': '\\', '/': '/', b: '\b', f: '\f', n: '\n', r: '\r', t: '\t' };
        if (e in map) { out += map[e]; i += 2; continue; }
        if (e === 'u') {
          const h = src.slice(i + 2, i + 6);
          if (!/^[0-9a-fA-F]{4}$/.test(h)) fail('bad \\u escape', i);
          out += String.fromCharCode(parseInt(h, 16));
          i += 6;
          continue;
        }
        fail('bad escape in string', i);
      }
      if (src.charCodeAt(i) < 0x20) fail('control character in string', i);
      out += c;
      i++;
    }
  }

  function value(ptr, keyInfo) {
    ws();
    if (i >= src.length) fail('unexpected end of text, a value was expected');
    const start = i;
    const c = src[i];
    let v, kind, children;
    if (c === '{') {
      kind = 'object'; v = {}; children = [];
      i++; ws();
      if (src[i] === '}') { i++; }
      else {
        for (;;) {
          ws();
          if (src[i] !== '"') fail('a key in double quotes was expected');
          const keyStart = i;
          const key = str();
          const keyEnd = i;
          ws();
          if (src[i] !== ':') fail('":" was expected after the key');
          i++;
          const childPtr = ptr + '/' + escapeToken(key);
          const dup = Object.prototype.hasOwnProperty.call(v, key);
          if (dup) {
            duplicates.push({ pointer: childPtr, keyStart, keyEnd });
            // Parse the duplicate's value without recording it over the first.
            const saved = new Map();
            for (const [k, n] of nodes) if (k === childPtr || k.startsWith(childPtr + '/')) saved.set(k, n);
            value(childPtr, { keyStart, keyEnd });
            for (const k of [...nodes.keys()]) if (k === childPtr || k.startsWith(childPtr + '/')) nodes.delete(k);
            for (const [k, n] of saved) nodes.set(k, n);
          } else {
            v[key] = value(childPtr, { keyStart, keyEnd });
            children.push(key);
          }
          ws();
          if (src[i] === ',') { i++; continue; }
          if (src[i] === '}') { i++; break; }
          fail('"," or "}" was expected');
        }
      }
    } else if (c === '[') {
      kind = 'array'; v = []; children = [];
      i++; ws();
      if (src[i] === ']') { i++; }
      else {
        for (let k = 0; ; k++) {
          v.push(value(ptr + '/' + k, null));
          children.push(String(k));
          ws();
          if (src[i] === ',') { i++; continue; }
          if (src[i] === ']') { i++; break; }
          fail('"," or "]" was expected');
        }
      }
    } else if (c === '"') {
      kind = 'string'; v = str();
    } else if (c === '-' || (c >= '0' && c <= '9')) {
      const m = /^-?(0|[1-9]\d*)(\.\d+)?([eE][+-]?\d+)?/.exec(src.slice(i, i + 400));
      if (!m) fail('bad number');
      kind = 'number'; v = Number(m[0]); i += m[0].length;
    } else if (src.startsWith('true', i)) { kind = 'boolean'; v = true; i += 4; }
    else if (src.startsWith('false', i)) { kind = 'boolean'; v = false; i += 5; }
    else if (src.startsWith('null', i)) { kind = 'null'; v = null; i += 4; }
    else fail(`unexpected character ${JSON.stringify(c)}`);
    const node = { kind, start, end: i };
    if (keyInfo) { node.keyStart = keyInfo.keyStart; node.keyEnd = keyInfo.keyEnd; }
    if (children) node.children = children;
    nodes.set(ptr, node);
    return v;
  }

  const v = value('', null);
  ws();
  if (i < src.length) fail('unexpected text after the JSON value');
  return { value: v, nodes, duplicates };
}

/** 1-based {line, col} of a character offset (col counts UTF-16 units). */
export function offsetToLineCol(text, offset) {
  const s = String(text);
  const o = Math.max(0, Math.min(offset, s.length));
  let line = 1, last = -1;
  for (let k = 0; k < o; k++) if (s.charCodeAt(k) === 10) { line++; last = k; }
  return { line, col: o - last };
}

/** Offset of the start of a 1-based line. */
export function lineStartOffset(text, line) {
  const s = String(text);
  let l = 1, k = 0;
  while (l < line && k < s.length) { if (s.charCodeAt(k) === 10) l++; k++; }
  return k;
}

/**
 * Where a pointer lands in the text.
 *   parsed: the result of parseWithPositions(text) (pass it to avoid reparsing)
 * Returns {pointer, found, exact, start, end, line, col, endLine}:
 *   exact = true when the pointer's own value is in the text; the range then
 *   covers "key": value for object members, the value for array items and
 *   the root.  When the member is absent, the range is the nearest present
 *   ancestor's key (or its opening bracket, for array items / the root), with
 *   exact = false and `missing` = the first absent token.
 */
export function locatePointer(text, pointer, parsed = null) {
  const p = parsed || parseWithPositions(text);
  let tokens;
  try { tokens = parsePointer(pointer); } catch { tokens = []; }
  let depth = tokens.length;
  let ptr = formatPointer(tokens);
  // Trailing "-" (RFC 6901 "after the last element") or any absent member:
  // walk up to the nearest present ancestor.
  while (!p.nodes.has(ptr) && depth > 0) { depth--; ptr = formatPointer(tokens.slice(0, depth)); }
  const node = p.nodes.get(ptr);
  const exact = depth === tokens.length;
  let start, end;
  if (exact) {
    start = node.keyStart !== undefined ? node.keyStart : node.start;
    end = node.end;
  } else if (node.keyStart !== undefined) {
    start = node.keyStart; end = node.keyEnd;          // the enclosing member's key
  } else {
    start = node.start; end = node.start + 1;           // the enclosing '{' or '['
  }
  const lc = offsetToLineCol(text, start);
  const endLc = offsetToLineCol(text, Math.max(start, end - 1));
  const out = { pointer: String(pointer ?? ''), found: ptr, exact, start, end, line: lc.line, col: lc.col, endLine: endLc.line };
  if (!exact) out.missing = tokens[depth];
  return out;
}

/**
 * Place every error of a 422 problem document in the text:
 *   errors: [{pointer, detail}]
 * Returns [{pointer, detail, start, end, line, col, exact, missing}] in
 * document order (then by pointer), for highlighting and the error list.
 * If the text does not parse, every error gets line 1 and exact = false.
 */
export function placeErrors(text, errors) {
  let parsed = null;
  try { parsed = parseWithPositions(text); } catch { parsed = null; }
  const out = (errors || []).map((e) => {
    const pointer = e && typeof e.pointer === 'string' ? e.pointer : '';
    const detail = e && e.detail !== undefined ? String(e.detail) : String(e && e.message || 'invalid');
    if (!parsed) return { pointer, detail, start: 0, end: 0, line: 1, col: 1, exact: false };
    return { ...locatePointer(text, pointer, parsed), detail };
  });
  out.sort((a, b) => a.start - b.start || a.pointer.localeCompare(b.pointer));
  return out;
}

/** Errors grouped by the line their range starts on: Map line -> [placed]. */
export function errorsByLine(placed) {
  const m = new Map();
  for (const e of placed) {
    if (!m.has(e.line)) m.set(e.line, []);
    m.get(e.line).push(e);
  }
  return m;
}
