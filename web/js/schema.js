// Reading the daemon's JSON Schema (GET /api/v1/schema/job) for the editor's
// hover documentation: the sub-schema at a JSON Pointer of the document and a
// one-line summary of its type and rules.  The lookup walks the raw schema, so
// it works while the text being edited is not valid JSON.
//
// Pure, no DOM (web/test/physics-view.test.mjs).

function decode(part) { return part.replace(/~1/g, '/').replace(/~0/g, '~'); }

/** Sub-schema for a document pointer ("/particles/species/0/count"), or null. */
export function schemaAt(schema, pointer) {
  let node = schema;
  const parts = String(pointer || '').split('/').slice(1).map(decode);
  for (const p of parts) {
    if (!node || typeof node !== 'object') return null;
    const alts = [node, ...(node.oneOf || []), ...(node.anyOf || []), ...(node.allOf || [])];
    let next = null;
    for (const a of alts) {
      if (a.properties && a.properties[p]) { next = a.properties[p]; break; }
      if (/^\d+$/.test(p) && a.items) { next = Array.isArray(a.items) ? a.items[Number(p)] || null : a.items; break; }
    }
    node = next;
  }
  return node || null;
}

/** "integer, 1 … 9007199254740992, default 1" style summary of a sub-schema. */
export function schemaSummary(s) {
  if (!s) return '';
  const bits = [];
  const type = Array.isArray(s.type) ? s.type.join(' | ') : s.type;
  if (s.enum) bits.push(`one of ${s.enum.map((v) => JSON.stringify(v)).join(', ')}`);
  else if (type) bits.push(type + (s.type === 'array' && s.items && s.items.type ? ` of ${s.items.type}` : ''));
  else if (s.oneOf || s.anyOf) bits.push((s.oneOf || s.anyOf).map((a) => a.type || (a.enum ? a.enum.map((v) => JSON.stringify(v)).join(' | ') : '…')).join(' or '));
  const lo = s.exclusiveMinimum !== undefined ? `> ${s.exclusiveMinimum}` : s.minimum !== undefined ? `≥ ${s.minimum}` : null;
  const hi = s.exclusiveMaximum !== undefined ? `< ${s.exclusiveMaximum}` : s.maximum !== undefined && s.maximum < 1e15 ? `≤ ${s.maximum}` : null;
  if (lo || hi) bits.push([lo, hi].filter(Boolean).join(', '));
  if (s.minItems !== undefined && s.minItems === s.maxItems) bits.push(`${s.minItems} items`);
  if (s.default !== undefined) bits.push(`default ${JSON.stringify(s.default)}`);
  if (Array.isArray(s.required) && s.required.length) bits.push(`requires ${s.required.join(', ')}`);
  return bits.join('; ');
}
