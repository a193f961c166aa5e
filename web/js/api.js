// A thin client of the spflowd HTTP API (server/API.md), base /api/v1.
//
// Authentication: the page trades the bearer token for the daemon's HttpOnly
// session cookie once (POST /session with the Authorization header); every
// later request, and the EventSource, rides on the cookie.  The token is never
// stored (no localStorage, no URL): it lives only in the form field until the
// session call returns.
//
// No DOM here; `fetch` is injectable so node tests can drive it.

export const API = '/api/v1';

/** 401: the page must ask for the token again. */
export class AuthError extends Error {
  constructor(message = 'authentication required') { super(message); this.name = 'AuthError'; this.status = 401; }
}

/** Any other non-2xx answer; `problem` holds the RFC 9457 document when there is one. */
export class HttpError extends Error {
  constructor(status, problem, text) {
    const msg = (problem && (problem.detail || problem.title)) || text || `HTTP ${status}`;
    super(msg);
    this.name = 'HttpError';
    this.status = status;
    this.problem = problem || null;
  }
}

function enc(s) { return encodeURIComponent(String(s)); }

/** A query string from an object, skipping null/undefined/'' values. */
export function query(params) {
  const parts = [];
  for (const [k, v] of Object.entries(params || {})) {
    if (v === null || v === undefined || v === '') continue;
    parts.push(`${enc(k)}=${enc(Array.isArray(v) ? v.join(',') : v)}`);
  }
  return parts.length ? '?' + parts.join('&') : '';
}

/** Normalise the particles answer to [{r:[x,y,z], radius, species}] (both documented shapes). */
export function normaliseParticles(ans) {
  if (!ans) return { step: null, time: null, box: null, particles: [] };
  // ?steps=1: the step of every particle frame
  const steps = Array.isArray(ans.steps) ? { steps: ans.steps } : {};
  if (Array.isArray(ans.particles)) return { step: ans.step ?? null, time: ans.time ?? null, box: ans.box || null, particles: ans.particles, ...steps };
  const pos = Array.isArray(ans.position) ? ans.position : [];
  const rad = ans.radius;
  const species = Array.isArray(ans.species) ? ans.species : null;
  const particles = pos.map((r, k) => ({
    r,
    radius: Array.isArray(rad) ? rad[k] : Number(rad),
    species: species ? species[k] : 0,
  }));
  return { step: ans.step ?? null, time: ans.time ?? null, box: ans.box || null, particles, ...steps };
}

/** The file manifest as an array (the daemon answers {items:[…]}; accept a bare array too). */
export function normaliseFiles(ans) {
  if (Array.isArray(ans)) return ans;
  if (ans && Array.isArray(ans.items)) return ans.items;
  return [];
}

export class Client {
  constructor({ fetch: f = (...a) => globalThis.fetch(...a), base = API, onAuthRequired = () => {} } = {}) {
    this.fetch = f;
    this.base = base;
    this.onAuthRequired = onAuthRequired;
  }

  async request(method, path, { body, headers = {}, accept = 'application/json', raw = false } = {}) {
    const h = { Accept: accept, ...headers };
    const init = { method, headers: h, credentials: 'same-origin', cache: 'no-store' };
    if (body !== undefined) {
      init.body = typeof body === 'string' ? body : JSON.stringify(body);
      h['Content-Type'] = 'application/json';
    }
    const r = await this.fetch(this.base + path, init);
    if (r.status === 401) {
      this.onAuthRequired();
      throw new AuthError();
    }
    if (!r.ok) {
      let problem = null, text = '';
      try { text = await r.text(); problem = JSON.parse(text); } catch { problem = null; }
      throw new HttpError(r.status, problem, text.slice(0, 300));
    }
    if (raw) return r;
    if (r.status === 204) return null;
    const ct = r.headers.get('Content-Type') || '';
    if (ct.includes('json')) return r.json();
    return r.text();
  }

  /** Trade the bearer token for the session cookie. Throws AuthError on a wrong token. */
  async login(token) {
    const r = await this.fetch(this.base + '/session', {
      method: 'POST', credentials: 'same-origin', cache: 'no-store',
      headers: { Authorization: `Bearer ${String(token).trim()}` },
    });
    if (r.status === 401) throw new AuthError('the daemon refused this token');
    if (!r.ok) throw new HttpError(r.status, null, `session: HTTP ${r.status}`);
    return true;
  }

  logout() { return this.request('DELETE', '/session'); }

  info() { return this.request('GET', '/info'); }
  examples() { return this.request('GET', '/examples'); }
  schema() { return this.request('GET', '/schema/job'); }

  listJobs({ state, limit = 100, cursor } = {}) {
    return this.request('GET', '/jobs' + query({ state, limit, cursor }));
  }

  /** Every page of the list (for the polling fallback and the first load), capped at `max`. */
  async allJobs({ state, max = 1000 } = {}) {
    const items = [];
    let cursor = null;
    do {
      const page = await this.listJobs({ state, limit: 200, cursor });
      items.push(...(page.items || []));
      cursor = page.next_cursor || null;
    } while (cursor && items.length < max);
    return items;
  }

  job(id) { return this.request('GET', `/jobs/${enc(id)}`); }

  /**
   * Submit (or with dryRun validate) a spec given as JSON text; the text is
   * sent as typed so the daemon sees exactly what the user sees.
   */
  submit(specText, { dryRun = false, idempotencyKey } = {}) {
    const headers = idempotencyKey && !dryRun ? { 'Idempotency-Key': idempotencyKey } : {};
    return this.request('POST', '/jobs' + (dryRun ? '?dry_run=1' : ''), { body: String(specText), headers });
  }

  cancel(id) { return this.request('POST', `/jobs/${enc(id)}/cancel`); }
  resume(id, steps) {
    return this.request('POST', `/jobs/${enc(id)}/resume`, steps ? { body: { steps: Number(steps) } } : {});
  }
  remove(id) { return this.request('DELETE', `/jobs/${enc(id)}`); }

  observables(id, { names, sinceStep } = {}) {
    return this.request('GET', `/jobs/${enc(id)}/observables` + query({ names, since_step: sinceStep }));
  }
  log(id, tail = 200) { return this.request('GET', `/jobs/${enc(id)}/log` + query({ tail }), { accept: 'text/plain' }); }
  async files(id) { return normaliseFiles(await this.request('GET', `/jobs/${enc(id)}/files`)); }
  fileUrl(id, name) { return `${this.base}/jobs/${enc(id)}/files/${String(name).split('/').map(enc).join('/')}`; }

  /**
   * GET /jobs/{id}/archive: a tar of every file, or of the `names` given
   * (comma-separated `names=`).  Daemons without it answer 404 to HEAD; 405
   * means the route is there (GET only).
   */
  archiveUrl(id, names) { return `${this.base}/jobs/${enc(id)}/archive` + query({ names }); }
  async hasArchive(id) {
    try {
      const r = await this.fetch(this.archiveUrl(id), { method: 'HEAD', credentials: 'same-origin', cache: 'no-store' });
      return r.ok || r.status === 405;
    } catch { return false; }
  }

  /** The raw slice response (decode with slice.js decodeSlice). */
  slice(id, params) {
    return this.request('GET', `/jobs/${enc(id)}/slice` + query(params), { accept: 'application/octet-stream', raw: true });
  }
  /** One particle frame; withSteps: also `steps`, the step of every frame (they have their own interval). */
  async particles(id, step, withSteps = false) {
    return normaliseParticles(await this.request('GET', `/jobs/${enc(id)}/particles` + query({ step, steps: withSteps ? 1 : undefined })));
  }
}
