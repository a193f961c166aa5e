// A stand-in for spflowd (server/API.md) for developing the page without the
// engine: the same routes, auth, SSE stream and slice format, with jobs that
// "run" on a timer and a synthetic field.  NOT used by the ctest e2e (that one
// runs the real daemon); `SPFLOW_E2E_SERVER=mock node e2e/e2e.mjs` uses it.
//
//   node e2e/mock_server.mjs --listen 127.0.0.1:0 --data DIR [--rate STEPS_PER_S]
// prints "spflowd (mock) listening on http://127.0.0.1:PORT" as its first line
// and writes DIR/port and DIR/token.

import http from 'node:http';
import { randomBytes, createHash, timingSafeEqual } from 'node:crypto';
import { readFileSync, writeFileSync, mkdirSync, existsSync, statSync } from 'node:fs';
import { join, dirname, extname, normalize } from 'node:path';
import { fileURLToPath } from 'node:url';
import { encodeSlice } from '../js/slice.js';

const WEB = join(dirname(fileURLToPath(import.meta.url)), '..');
const args = process.argv.slice(2);
const opt = (name, def) => { const k = args.indexOf(name); return k >= 0 ? args[k + 1] : def; };
const [host, portStr] = opt('--listen', '127.0.0.1:0').split(':');
const DATA = opt('--data', join(process.cwd(), 'mock-data'));
const RATE = Number(opt('--rate', '25'));
const MAX_RUNNING = Number(opt('--max-running', '1'));
mkdirSync(DATA, { recursive: true });
const TOKEN = existsSync(join(DATA, 'token')) ? readFileSync(join(DATA, 'token'), 'utf8').trim() : randomBytes(32).toString('hex');
writeFileSync(join(DATA, 'token'), TOKEN + '\n', { mode: 0o600 });
const SESSION = createHash('sha256').update('session:' + TOKEN).digest('hex');

// ---- examples and validation -------------------------------------------------

const EXAMPLES = [
  { name: 'sediment', spec: { schema: 'spflow/job/1', name: 'sediment, 4 particles', mode: 'navier_stokes', mesh: { n: [32, 32, 32] },
    particles: { radius: 4, xi: 1, species: [{ count: 4, mass_ratio: 1.5 }] }, gravity: { g: 0.01 },
    steps: 300, output: { every: 50, fields: ['velocity', 'phi'] } } },
  { name: 'shear', spec: { schema: 'spflow/job/1', name: 'shear, 8 particles', mode: 'shear', mesh: { n: [32, 32, 32] }, shear: { rate: 0.01 },
    particles: { radius: 4, xi: 1, species: [{ count: 8 }], init: { type: 'random' } }, steps: 400, output: { every: 50 } } },
  { name: 'electrophoresis', spec: { schema: 'spflow/job/1', name: 'electrophoresis', mode: 'electrolyte', mesh: { n: [32, 32, 32] },
    electrolyte: { salt: { debye_length: 4 }, field: { type: 'dc', E: [0.1, 0, 0] } },
    particles: { radius: 4, xi: 2, species: [{ count: 1, charge: 50 }] }, steps: 300,
    output: { every: 50, fields: ['velocity', 'phi', 'potential', 'charge', 'ions'] } } },
];

const TOP = ['schema', 'name', 'mode', 'mesh', 'fluid', 'shear', 'electrolyte', 'particles', 'gravity', 'time', 'steps', 'output', 'seed'];
const isInt = (v) => typeof v === 'number' && Number.isInteger(v);

function validate(spec) {
  const errs = [];
  const e = (pointer, detail) => errs.push({ pointer, rule: 'range', detail });
  if (!spec || typeof spec !== 'object' || Array.isArray(spec)) { e('', 'must be an object'); return errs; }
  for (const k of Object.keys(spec)) if (!TOP.includes(k)) e('/' + k, `unknown key "${k}"`);
  if (spec.schema !== undefined && spec.schema !== 'spflow/job/1') e('/schema', `must be "spflow/job/1" (got ${JSON.stringify(spec.schema)})`);
  if (spec.name !== undefined && (typeof spec.name !== 'string' || spec.name.length > 128)) e('/name', 'must be a string of at most 128 characters');
  if (!['navier_stokes', 'shear', 'electrolyte'].includes(spec.mode)) e('/mode', `must be one of navier_stokes, shear, electrolyte (got ${JSON.stringify(spec.mode)})`);
  if (!spec.mesh) e('/mesh', 'required');
  else if (!Array.isArray(spec.mesh.n) || spec.mesh.n.length !== 3) e('/mesh/n', 'must be [nx, ny, nz]');
  else spec.mesh.n.forEach((v, k) => { if (!isInt(v) || v % 2 || v < 8 || v > 1024) e(`/mesh/n/${k}`, `must be an even integer in [8, 1024] (got ${JSON.stringify(v)})`); });
  if (spec.steps === undefined) e('/steps', 'required');
  else if (!isInt(spec.steps) || spec.steps < 1) e('/steps', `must be an integer >= 1 (got ${JSON.stringify(spec.steps)})`);
  if (spec.mode === 'shear' && !(spec.shear && typeof spec.shear.rate === 'number')) e(spec.shear ? '/shear/rate' : '/shear', 'required in mode shear');
  if (spec.mode === 'electrolyte' && !spec.electrolyte) e('/electrolyte', 'required in mode electrolyte');
  const p = spec.particles;
  if (p) {
    if (!(typeof p.radius === 'number' && p.radius > 0)) e('/particles/radius', `must be a number > 0 (got ${JSON.stringify(p.radius)})`);
    if (!(typeof p.xi === 'number' && p.xi > 0)) e('/particles/xi', 'must be a number > 0');
    if (!Array.isArray(p.species) || !p.species.length) e('/particles/species', 'must be an array of 1 to 16 species');
    else p.species.forEach((s, k) => { if (!isInt(s.count) || s.count < 0) e(`/particles/species/${k}/count`, `must be an integer >= 0 (got ${JSON.stringify(s.count)})`); });
  }
  if (spec.output && spec.output.every !== undefined && (!isInt(spec.output.every) || spec.output.every < 1)) e('/output/every', 'must be an integer >= 1');
  return errs;
}

function resolve(spec) {
  const s = JSON.parse(JSON.stringify(spec));
  s.schema ??= 'spflow/job/1';
  s.name ??= '';
  s.mesh.dx ??= 1;
  s.output = { every: Math.max(1, Math.floor(s.steps / 100)), fields: ['velocity', 'phi'], formats: ['hdf5'], ...(s.output || {}) };
  s.seed ??= 1;
  return s;
}

// ---- jobs ----------------------------------------------------------------------

const jobs = new Map();
let seq = 0;
let eventId = Date.now();
const clients = new Set();
const ring = [];

function ulidish() { seq++; return (Date.now().toString(36) + seq.toString(36).padStart(4, '0') + randomBytes(4).toString('hex')).toUpperCase(); }
const now = () => new Date().toISOString().replace(/\.\d+Z$/, 'Z');

function emit(type, data) {
  const id = ++eventId;
  const text = `id: ${id}\nevent: ${type}\ndata: ${JSON.stringify(data)}\n\n`;
  ring.push({ id, text });
  if (ring.length > 4096) ring.shift();
  for (const res of clients) res.write(text);
}

function publicJob(j, withSpec) {
  const o = { id: j.id, name: j.name, mode: j.spec.mode, state: j.state, error: j.error, priority: j.priority, attempt: j.attempt,
    exit_code: null, created_at: j.created_at, started_at: j.started_at, finished_at: j.finished_at, updated_at: j.updated_at,
    has_checkpoint: j.has_checkpoint, progress: j.progress };
  if (withSpec) o.spec = j.spec;
  return o;
}

function setState(j, state, error = null) {
  j.state = state; j.error = error; j.updated_at = now();
  if (state === 'running' && !j.started_at) j.started_at = now();
  if (['completed', 'failed', 'cancelled'].includes(state)) j.finished_at = now();
  emit('state', { job: j.id, state, error });
  schedule();
}

function makeParticles(spec) {
  const n = spec.particles ? spec.particles.species.reduce((a, s) => a + s.count, 0) : 0;
  const L = spec.mesh.n.map((k) => k * spec.mesh.dx);
  const R = spec.particles ? spec.particles.radius : 0;
  let s = spec.seed || 1;
  const rnd = () => ((s = (s * 16807) % 2147483647) / 2147483647);
  const out = [];
  for (let k = 0; k < n; k++) out.push({ r: L.map((l) => R + rnd() * (l - 2 * R)), v: [rnd() - 0.5, rnd() - 0.5, rnd() - 0.5].map((x) => x * 0.02) });
  return out;
}

function observablesRow(j, step) {
  const t = step * 0.05;
  const row = { step, time: t, kinetic_energy: 1e-3 * (1 - Math.exp(-t / 3)) + 1e-5 * Math.sin(t), max_divergence: 1e-13,
    mean_velocity_x: 0, mean_velocity_y: 0, mean_velocity_z: 0,
    vp_x: 0.01 * Math.sin(t / 2), vp_y: -0.02 * (1 - Math.exp(-t / 4)), vp_z: 0.005 * Math.cos(t / 3),
    wp_x: 0, wp_y: 0, wp_z: 0, fh_x: 0, fh_y: 0, fh_z: 0, th_x: 0, th_y: 0, th_z: 0 };
  if (j.spec.mode === 'shear') {
    const rate = j.spec.shear.rate;
    row.shear_rate_obs = rate; row.strain = rate * t;
    row.eta_einstein = 1 + 2.5 * 0.1;
    row.eta_eff = row.eta_einstein + 0.1 * Math.exp(-t / 5) * Math.cos(t);
    row.stress_xy = row.eta_eff * rate;
  } else if (j.spec.mode === 'electrolyte') {
    row.total_ion_charge = -50 + 1e-9 * Math.sin(t);
    row.ion_total_0 = 1000 + 5 * Math.exp(-t);
    row.ion_total_1 = 950 - 5 * Math.exp(-t);
    row.free_energy_ideal = -10 * (1 - Math.exp(-t / 2));
    row.free_energy_electrostatic = 5 * Math.exp(-t / 2);
    row.mobility = row.vp_x / 0.1;
  }
  return row;
}

function schedule() {
  const running = [...jobs.values()].filter((j) => j.state === 'running' || j.state === 'cancelling').length;
  let free = MAX_RUNNING - running;
  const queued = [...jobs.values()].filter((j) => j.state === 'queued').sort((a, b) => b.priority - a.priority || a.seq - b.seq);
  for (const j of queued) { if (free-- <= 0) break; start(j); }
}

function start(j) {
  setState(j, 'running');
  j.log.push(`spflow run: ${j.name} (${j.spec.mode}), ${j.spec.mesh.n.join('x')} grid, ${j.particles.length} particles`);
  emit('log', { job: j.id, line: j.log[j.log.length - 1] });
  const t0 = Date.now(), step0 = j.step;
  j.timer = setInterval(() => {
    if (j.state === 'cancelling') {
      clearInterval(j.timer);
      j.has_checkpoint = true;
      j.log.push(`SIGTERM: checkpoint at step ${j.step}, exiting`);
      emit('log', { job: j.id, line: j.log[j.log.length - 1] });
      setState(j, 'cancelled');
      return;
    }
    const target = Math.min(j.spec.steps, step0 + Math.floor(((Date.now() - t0) / 1000) * RATE));
    while (j.step < target) {
      j.step++;
      const row = observablesRow(j, j.step);
      for (const k of Object.keys(row)) (j.columns[k] ||= []).push(row[k]);
      for (const p of j.particles) p.r = p.r.map((x, a) => x + p.v[a]);
      if (j.step % j.spec.output.every === 0) {
        j.snapshots.push(j.step);
        j.log.push(`step ${j.step}: snapshot written`);
        emit('log', { job: j.id, line: j.log[j.log.length - 1] });
      }
    }
    const steps = j.spec.steps, rate = RATE;
    const row = observablesRow(j, j.step);
    j.progress = { step: j.step, steps, time: row.time, fraction: j.step / steps, steps_per_s: rate, eta_s: (steps - j.step) / rate, observables: row };
    emit('progress', { job: j.id, ...j.progress });
    if (j.step >= steps) {
      clearInterval(j.timer);
      j.has_checkpoint = true;
      j.log.push('done');
      setState(j, 'completed');
    }
  }, 200);
}

function createJob(spec, priority = 0) {
  const s = resolve(spec);
  const j = { id: ulidish(), seq, name: s.name, spec: s, state: 'queued', error: null, priority, attempt: 1, created_at: now(),
    started_at: null, finished_at: null, updated_at: now(), has_checkpoint: false, progress: null, step: 0, columns: {},
    snapshots: [], log: [], particles: makeParticles(s) };
  // Step 0 is a snapshot too.
  j.snapshots.push(0);
  jobs.set(j.id, j);
  emit('state', { job: j.id, state: 'queued', error: null });
  schedule();
  return j;
}

// ---- synthetic field slices ------------------------------------------------------

function field(j, name, comp, x, y, z) {
  const L = j.spec.mesh.n;
  const R = j.spec.particles ? j.spec.particles.radius : 1, xi = j.spec.particles ? j.spec.particles.xi : 1;
  let phi = 0;
  for (const p of j.particles) {
    const d = [x, y, z].map((v, a) => { let q = v - p.r[a]; q -= L[a] * Math.round(q / L[a]); return q; });
    const r = Math.hypot(...d);
    phi = Math.max(phi, 0.5 * (Math.tanh((R - r) / xi) + 1));
  }
  const u = [Math.sin((2 * Math.PI * y) / L[1]) * 0.01, Math.cos((2 * Math.PI * z) / L[2]) * 0.005, Math.sin((2 * Math.PI * x) / L[0]) * 0.003];
  if (name === 'phi') return phi;
  if (name === 'u' || name === 'velocity') return comp === 'mag' || comp === undefined ? Math.hypot(...u) : u[Number(comp)];
  if (name === 'pressure') return Math.cos((2 * Math.PI * x) / L[0]) * Math.cos((2 * Math.PI * y) / L[1]);
  return phi * 0.3 + 0.1 * Math.sin((2 * Math.PI * (x + y)) / L[0]);
}

function slice(j, q) {
  const n = j.spec.mesh.n;
  const axis = q.get('axis') || 'z';
  const a = ['x', 'y', 'z'].indexOf(axis);
  if (a < 0) return { status: 422, detail: 'axis must be x, y or z' };
  const idx = Number(q.get('index') ?? 0);
  if (!Number.isInteger(idx) || idx < 0 || idx >= n[a]) return { status: 422, detail: `index must be in [0, ${n[a] - 1}]` };
  const f = q.get('field') || 'phi';
  if (!['phi', 'u', 'velocity', 'pressure', 'potential', 'charge', 'ion_0', 'ion_1'].includes(f)) return { status: 422, detail: 'unknown field' };
  const step = q.get('step') !== null ? Number(q.get('step')) : j.snapshots[j.snapshots.length - 1];
  if (!j.snapshots.includes(step)) return { status: 404, detail: `no snapshot at step ${step}` };
  const rest = [0, 1, 2].filter((k) => k !== a);
  const cols = n[rest[0]], rows = n[rest[1]];
  const vals = new Float32Array(rows * cols);
  let lo = Infinity, hi = -Infinity;
  for (let r = 0; r < rows; r++) for (let c = 0; c < cols; c++) {
    const pos = [0, 0, 0]; pos[a] = idx; pos[rest[0]] = c; pos[rest[1]] = r;
    const v = field(j, f, q.get('component') ?? 'mag', ...pos);
    vals[r * cols + c] = v; lo = Math.min(lo, v); hi = Math.max(hi, v);
  }
  return { status: 200, body: Buffer.from(encodeSlice(vals)), headers: { 'X-Shape': `${rows},${cols}`, 'X-Step': String(step), 'X-Time': String(step * 0.05), 'X-Min': String(lo), 'X-Max': String(hi), 'X-Field': f, 'X-Axis': axis } };
}

// ---- HTTP ------------------------------------------------------------------------

const MIME = { '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.css': 'text/css; charset=utf-8', '.png': 'image/png', '.svg': 'image/svg+xml' };

function send(res, status, body, headers = {}) {
  const h = { 'X-Request-Id': randomBytes(4).toString('hex'), ...headers };
  if (body !== undefined && typeof body !== 'string' && !Buffer.isBuffer(body)) {
    body = JSON.stringify(body);
    h['Content-Type'] ??= 'application/json; charset=utf-8';
  }
  res.writeHead(status, h);
  res.end(body);
}

function problem(res, status, type, title, detail, extra = {}) {
  send(res, status, JSON.stringify({ type: `https://spflow.invalid/problems/${type}`, title, status, detail, ...extra }), { 'Content-Type': 'application/problem+json' });
}

function authed(req) {
  const a = req.headers.authorization || '';
  if (a.startsWith('Bearer ')) {
    const t = Buffer.from(a.slice(7).trim()), k = Buffer.from(TOKEN);
    return t.length === k.length && timingSafeEqual(t, k);
  }
  const m = /(?:^|;\s*)spflow_session=([0-9a-f]+)/.exec(req.headers.cookie || '');
  return !!m && m[1] === SESSION;
}

function serveStatic(res, path) {
  let rel = path === '/' ? '/index.html' : path;
  if (rel.startsWith('/ui/')) rel = rel.slice(3);
  if (rel === '/' || rel === '') rel = '/index.html';
  const file = normalize(join(WEB, rel));
  if (!file.startsWith(WEB) || file.includes('node_modules') || file.includes(`${'/'}test${'/'}`) || !existsSync(file) || !statSync(file).isFile()) {
    return problem(res, 404, 'not-found', 'Not found', path);
  }
  send(res, 200, readFileSync(file), { 'Content-Type': MIME[extname(file)] || 'application/octet-stream',
    'Content-Security-Policy': "default-src 'self'; img-src 'self' blob: data:; style-src 'self'", 'X-Content-Type-Options': 'nosniff', 'Cache-Control': 'no-cache' });
}

async function body(req) {
  const chunks = [];
  for await (const c of req) chunks.push(c);
  return Buffer.concat(chunks).toString('utf8');
}

const server = http.createServer(async (req, res) => {
  const url = new URL(req.url, 'http://x');
  const path = url.pathname, q = url.searchParams, M = req.method;
  if (!path.startsWith('/api/')) return M === 'GET' || M === 'HEAD' ? serveStatic(res, path) : problem(res, 405, 'method-not-allowed', 'Method not allowed', M);
  const api = path.slice('/api/v1'.length);
  if (api === '/health') return send(res, 200, { status: 'ok' });
  if (!authed(req)) return problem(res, 401, 'unauthorized', 'Unauthorized', 'a bearer token or session cookie is required', {});
  if (api === '/session' && M === 'POST') return send(res, 204, undefined, { 'Set-Cookie': `spflow_session=${SESSION}; HttpOnly; SameSite=Strict; Path=/` });
  if (api === '/session' && M === 'DELETE') return send(res, 204, undefined, { 'Set-Cookie': 'spflow_session=; HttpOnly; SameSite=Strict; Path=/; Max-Age=0' });
  if (api === '/info') return send(res, 200, { version: '0.0.0-mock', api: 'v1', features: { hdf5: true, vtk: true, sse: true } });
  if (api === '/examples') return send(res, 200, EXAMPLES);
  if (api === '/schema/job') return send(res, 200, { $schema: 'https://json-schema.org/draft/2020-12/schema', type: 'object' });
  if (api === '/events') {
    res.writeHead(200, { 'Content-Type': 'text/event-stream', 'Cache-Control': 'no-store', Connection: 'keep-alive' });
    res.write('retry: 3000\n\n');
    const last = Number(req.headers['last-event-id'] || 0);
    if (last) for (const e of ring) if (e.id > last) res.write(e.text);
    clients.add(res);
    const hb = setInterval(() => res.write(': ping\n\n'), 15000);
    req.on('close', () => { clients.delete(res); clearInterval(hb); });
    return;
  }
  if (api === '/jobs' && M === 'GET') {
    const states = q.get('state') ? q.get('state').split(',') : null;
    const limit = Math.min(200, Number(q.get('limit') || 50));
    let list = [...jobs.values()].sort((a, b) => b.seq - a.seq);
    if (states) list = list.filter((j) => states.includes(j.state));
    const offset = Number(q.get('cursor') || 0);
    const items = list.slice(offset, offset + limit).map((j) => publicJob(j, false));
    return send(res, 200, { items, next_cursor: offset + limit < list.length ? String(offset + limit) : null });
  }
  if (api === '/jobs' && M === 'POST') {
    if (!(req.headers['content-type'] || '').startsWith('application/json')) return problem(res, 415, 'unsupported-media-type', 'Unsupported media type', 'send application/json');
    const text = await body(req);
    let spec;
    try { spec = JSON.parse(text); } catch (e) { return problem(res, 400, 'bad-request', 'Malformed JSON', e.message); }
    const errors = validate(spec);
    if (errors.length) return problem(res, 422, 'validation', 'Job specification is invalid', `${errors.length} field${errors.length === 1 ? '' : 's'} failed validation`, { errors });
    if (q.get('dry_run') === '1' || q.get('dry_run') === 'true') return send(res, 200, { valid: true, spec: resolve(spec) });
    const j = createJob(spec, Number(q.get('priority') || 0));
    return send(res, 201, publicJob(j, true), { Location: `/api/v1/jobs/${j.id}` });
  }
  const m = /^\/jobs\/([^/]+)(\/.*)?$/.exec(api);
  if (!m) return problem(res, 404, 'not-found', 'Not found', path);
  const j = jobs.get(m[1]);
  if (!j) return problem(res, 404, 'not-found', 'No such job', m[1]);
  const sub = m[2] || '';
  if (sub === '' && M === 'GET') return send(res, 200, publicJob(j, true));
  if (sub === '' && M === 'DELETE') {
    if (!['completed', 'failed', 'cancelled', 'interrupted'].includes(j.state)) return problem(res, 409, 'conflict-state', 'Conflict', `job is ${j.state}`);
    jobs.delete(j.id);
    emit('deleted', { job: j.id });
    return send(res, 204);
  }
  if (sub === '/cancel' && M === 'POST') {
    if (j.state === 'running') { j.state = 'cancelling'; emit('state', { job: j.id, state: 'cancelling', error: null }); return send(res, 202, publicJob(j, true)); }
    if (j.state === 'queued') setState(j, 'cancelled');
    return send(res, 200, publicJob(j, true));
  }
  if (sub === '/resume' && M === 'POST') {
    if (!j.has_checkpoint || !['completed', 'failed', 'cancelled', 'interrupted'].includes(j.state)) return problem(res, 409, 'conflict-state', 'Conflict', 'no checkpoint or job not finished');
    const t = await body(req);
    let b = {};
    if (t.trim()) { try { b = JSON.parse(t); } catch { return problem(res, 400, 'bad-request', 'Malformed JSON', 'body'); } }
    if (b.steps !== undefined) {
      if (!isInt(b.steps) || b.steps <= j.step) {
        return problem(res, 422, 'validation', 'Job specification is invalid', 'bad resume request',
          { errors: [{ pointer: '/steps', rule: 'range', detail: `must exceed the checkpoint's step ${j.step} (got ${JSON.stringify(b.steps)})` }] });
      }
      j.spec.steps = b.steps;
    }
    j.attempt++; j.finished_at = null;
    setState(j, 'queued');
    return send(res, 201, publicJob(j, true), { Location: `/api/v1/jobs/${j.id}` });
  }
  if (sub === '/observables') {
    const since = Number(q.get('since_step') ?? -1);
    const names = q.get('names') ? q.get('names').split(',') : Object.keys(j.columns);
    const steps = j.columns.step || [];
    const keep = steps.map((s) => s > since);
    const columns = {};
    for (const n of new Set(['step', ...names])) if (j.columns[n]) columns[n] = j.columns[n].filter((_, k) => keep[k]);
    return send(res, 200, { names: Object.keys(columns), columns });
  }
  if (sub === '/log') {
    const tail = Number(q.get('tail') || 0);
    const lines = tail ? j.log.slice(-tail) : j.log;
    return send(res, 200, lines.join('\n') + (lines.length ? '\n' : ''), { 'Content-Type': 'text/plain; charset=utf-8' });
  }
  if (sub === '/files') {
    const items = [];
    for (const s of j.snapshots) items.push({ name: `vtk/snap_${String(s).padStart(8, '0')}.vti`, size: 4096 + s, sha256: createHash('sha256').update(j.id + s).digest('hex'), media_type: 'application/xml', step: s, href: `/api/v1/jobs/${j.id}/files/vtk/snap_${String(s).padStart(8, '0')}.vti` });
    if (j.state === 'completed') items.push({ name: 'result.h5', size: 123456, sha256: createHash('sha256').update(j.id).digest('hex'), media_type: 'application/x-hdf5', step: null, href: `/api/v1/jobs/${j.id}/files/result.h5` });
    return send(res, 200, { items });
  }
  if (sub.startsWith('/files/')) return send(res, 200, `mock file ${sub.slice(7)} of ${j.id}\n`, { 'Content-Type': 'application/octet-stream' });
  if (sub === '/slice') {
    const r = slice(j, q);
    if (r.status !== 200) return problem(res, r.status, r.status === 404 ? 'not-found' : 'validation', 'Slice unavailable', r.detail);
    return send(res, 200, r.body, { 'Content-Type': 'application/octet-stream', ...r.headers });
  }
  if (sub === '/particles') {
    return send(res, 200, { step: j.step, time: j.step * 0.05, n: j.particles.length, position: j.particles.map((p) => p.r.map((x, a) => ((x % j.spec.mesh.n[a]) + j.spec.mesh.n[a]) % j.spec.mesh.n[a])), radius: j.particles.map(() => j.spec.particles.radius) });
  }
  return problem(res, 404, 'not-found', 'Not found', path);
});

server.listen(Number(portStr || 0), host || '127.0.0.1', () => {
  const { port } = server.address();
  writeFileSync(join(DATA, 'port'), `${port}\n`);
  console.log(`spflowd (mock) listening on http://${host}:${port}`);
});
for (const sig of ['SIGINT', 'SIGTERM']) process.on(sig, () => { for (const c of clients) c.end(); server.close(); process.exit(0); });
