// The job document's `resources` object (docs/job-spec.md): where and how
// the job runs -- backend, ranks, threads, nodes, walltime, partition.  The
// submit form edits it through these pure functions, so the spec in the
// editor stays the one thing that is submitted (and the daemon's errors
// at /resources/... land on its fields).

/** The keys of `resources`, with the kind of value the form holds. */
export const RESOURCE_KEYS = [
  ['backend', 'enum'], ['ranks', 'int'], ['threads', 'int'], ['nodes', 'int'],
  ['walltime', 'int'], ['partition', 'string'],
];

/**
 * The form's values from a spec text: {backend: 'slurm', ranks: '2', ...}
 * (strings; '' for absent keys), or null when the text is not a JSON object.
 */
export function readResources(text) {
  let spec;
  try { spec = JSON.parse(text); } catch { return null; }
  if (!spec || typeof spec !== 'object' || Array.isArray(spec)) return null;
  const r = spec.resources && typeof spec.resources === 'object' ? spec.resources : {};
  const out = {};
  for (const [k] of RESOURCE_KEYS) out[k] = r[k] === undefined || r[k] === null ? '' : String(r[k]);
  return out;
}

/**
 * The spec text with `resources` set from the form's values: empty values
 * leave the key out (the daemon's default), numbers become integers when
 * they are ones (anything else is kept as typed, for the daemon to name
 * the field), and no key left removes the object.  Returns null when the
 * text is not a JSON object (the editor shows the syntax error).
 */
export function applyResources(text, values) {
  let spec;
  try { spec = JSON.parse(text); } catch { return null; }
  if (!spec || typeof spec !== 'object' || Array.isArray(spec)) return null;
  const res = {};
  for (const [k, kind] of RESOURCE_KEYS) {
    const v = values[k] === undefined || values[k] === null ? '' : String(values[k]).trim();
    if (v === '') continue;
    res[k] = kind === 'int' && /^-?\d+$/.test(v) ? Number(v) : v;
  }
  if (Object.keys(res).length) spec.resources = res;
  else delete spec.resources;
  return JSON.stringify(spec, null, 2) + '\n';
}

/** A one-line summary of a job's resources: "slurm · 2 ranks × 4 threads · 10 min · debug". */
export function resourcesText(job) {
  const r = (job && job.spec && job.spec.resources) || {};
  const parts = [job && job.backend ? job.backend : (r.backend || 'local')];
  const ranks = r.ranks ?? 1;
  const threads = r.threads ? `${r.threads} thread${r.threads === 1 ? '' : 's'}` : 'default threads';
  parts.push(`${ranks} rank${ranks === 1 ? '' : 's'} × ${threads}`);
  if (r.nodes && r.nodes > 1) parts.push(`${r.nodes} nodes`);
  if (r.walltime) parts.push(`walltime ${r.walltime} s`);
  if (r.partition) parts.push(`partition ${r.partition}`);
  return parts.join(' · ');
}

/** Where a job runs, for the queue: "slurm #42 · Resources", "" for local jobs. */
export function whereText(job) {
  if (!job || !job.backend || job.backend === 'local') return '';
  let s = job.backend;
  if (job.scheduler_id !== null && job.scheduler_id !== undefined) s += ` #${job.scheduler_id}`;
  if (job.state === 'queued' && job.reason) s += ` · ${job.reason}`;
  return s;
}
