// Live updates: parsing and dispatch of the daemon's Server-Sent Events, the
// job-record updates they imply, and the connection manager that keeps ONE
// EventSource for the whole page and falls back to polling with back-off.
//
// The page opens exactly one `new EventSource('/api/v1/events')` (browsers cap
// HTTP/1.1 connections per origin at about six, shared by all tabs).  Events:
//   progress  {"job","step","steps","time","fraction","steps_per_s","eta_s","observables":{}}
//   state     {"job","state","error"}
//   log       {"job","line"}
//   deleted   {"job"}            after DELETE /jobs/{id}
// plus heartbeat comments.  Nothing here touches the DOM, so node --test can
// exercise all of it (web/test/sse.test.mjs).

/**
 * Incremental parser for the text/event-stream format (WHATWG HTML §9.2.6).
 * push(chunk) returns the events completed by the chunk, each
 *   {type, data, id, retry}
 * where type defaults to "message", data joins multiple data: lines with "\n",
 * and id is the last event id seen (sticky, as in the spec).  Comment lines
 * (": ping") are counted in `comments` but produce no event.
 */
export class SSEParser {
  constructor() {
    this.buf = '';
    this.lastEventId = '';
    this.comments = 0;
    this.retry = null;
    this._reset();
    this._sawCR = false;
  }

  _reset() { this.type = ''; this.data = []; this.hasData = false; }

  push(chunk) {
    const events = [];
    let s = this.buf + chunk;
    // A "\r\n" may be split across chunks: drop a "\n" that follows a "\r"
    // that ended the previous chunk.
    if (this._sawCR && s.startsWith('\n')) s = s.slice(1);
    this._sawCR = false;
    let start = 0;
    for (let i = 0; i < s.length; i++) {
      const ch = s.charCodeAt(i);
      if (ch !== 10 && ch !== 13) continue;
      this._line(s.slice(start, i), events);
      if (ch === 13) {
        if (i + 1 < s.length) { if (s.charCodeAt(i + 1) === 10) i++; }
        else this._sawCR = true;
      }
      start = i + 1;
    }
    this.buf = s.slice(start);
    return events;
  }

  /** End of stream: a trailing event without its blank line is discarded (per spec). */
  end() { this.buf = ''; this._reset(); return []; }

  _line(line, events) {
    if (line === '') {                       // dispatch
      if (this.hasData) {
        events.push({ type: this.type || 'message', data: this.data.join('\n'), id: this.lastEventId, retry: this.retry });
      }
      this._reset();
      return;
    }
    if (line.charCodeAt(0) === 58) { this.comments++; return; }   // ':' comment / heartbeat
    const colon = line.indexOf(':');
    let field = line, value = '';
    if (colon >= 0) {
      field = line.slice(0, colon);
      value = line.slice(colon + 1);
      if (value.charCodeAt(0) === 32) value = value.slice(1);
    }
    switch (field) {
      case 'event': this.type = value; break;
      case 'data': this.data.push(value); this.hasData = true; break;
      case 'id': if (!value.includes('\0')) this.lastEventId = value; break;
      case 'retry': if (/^\d+$/.test(value)) this.retry = Number(value); break;
      default: break;                        // unknown fields are ignored
    }
  }
}

/** Event types the page understands. */
export const EVENT_TYPES = ['progress', 'state', 'log', 'deleted'];

/**
 * Decode one event's data into {type, job, payload, id} or null when it is not
 * a job event we understand (bad JSON, no job id, unknown type).
 */
export function decodeEvent(type, data, id = '') {
  if (!EVENT_TYPES.includes(type)) return null;
  let payload;
  try { payload = JSON.parse(data); } catch { return null; }
  if (!payload || typeof payload !== 'object' || Array.isArray(payload)) return null;
  const job = payload.job ?? payload.id;
  if (job === undefined || job === null || job === '') return null;
  return { type, job: String(job), payload, id };
}

/**
 * Fan-out of decoded events: listeners by type ('*' for all) and by job id.
 * on()/onJob() return an unsubscribe function.  A listener that throws does
 * not stop the others (the error goes to `onError`).
 */
export class EventHub {
  constructor(onError = () => {}) {
    this.byType = new Map();
    this.byJob = new Map();
    this.onError = onError;
    this.count = 0;
  }

  _add(map, key, fn) {
    if (!map.has(key)) map.set(key, new Set());
    map.get(key).add(fn);
    return () => { const s = map.get(key); if (s) { s.delete(fn); if (!s.size) map.delete(key); } };
  }

  on(type, fn) { return this._add(this.byType, type, fn); }
  onJob(id, fn) { return this._add(this.byJob, String(id), fn); }

  dispatch(ev) {
    if (!ev) return;
    this.count++;
    const targets = [
      ...(this.byType.get(ev.type) || []),
      ...(this.byType.get('*') || []),
      ...(this.byJob.get(ev.job) || []),
    ];
    for (const fn of targets) {
      try { fn(ev); } catch (e) { this.onError(e, ev); }
    }
  }
}

/**
 * A job record updated by an event, as a new object (the input is not
 * modified).  progress events merge into job.progress; state events set
 * state/error and the matching timestamp when the event carries one.
 */
export function applyEvent(job, ev) {
  const j = { ...(job || { id: ev.job }) };
  const p = ev.payload || {};
  if (ev.type === 'progress') {
    const prog = { ...(j.progress || {}) };
    for (const k of ['step', 'steps', 'time', 'fraction', 'steps_per_s', 'eta_s']) {
      if (p[k] !== undefined) prog[k] = p[k];
    }
    if (p.observables && typeof p.observables === 'object') prog.observables = p.observables;
    j.progress = prog;
    // A progress event implies the engine is running, unless a later state says otherwise.
    if (j.state === 'queued' || j.state === undefined) j.state = 'running';
  } else if (ev.type === 'state') {
    if (p.state !== undefined) j.state = p.state;
    if (p.error !== undefined) j.error = p.error;
    // the scheduler's reason comes with queued states (Slurm); it goes with them
    if (p.reason !== undefined) j.reason = p.reason;
    else if (p.state !== undefined && p.state !== 'queued' && j.reason) j.reason = null;
    for (const k of ['started_at', 'finished_at', 'created_at']) if (p[k] !== undefined) j[k] = p[k];
    if (p.state === 'completed' && j.progress && j.progress.steps !== undefined) {
      j.progress = { ...j.progress, fraction: 1, eta_s: 0 };
    }
  }
  return j;
}

/**
 * For the polling fallback: the events that turn the `prev` records into the
 * freshly listed `jobs`.  prev is a Map id -> job.  A new or changed state
 * gives a state event, a changed step gives a progress event.
 */
export function diffJobs(prev, jobs) {
  const events = [];
  for (const j of jobs) {
    const id = String(j.id);
    const old = prev.get(id);
    if (!old || old.state !== j.state || (old.error ?? null) !== (j.error ?? null)) {
      events.push({ type: 'state', job: id, payload: { job: id, state: j.state, error: j.error ?? null }, id: '' });
    }
    const np = j.progress || {};
    const op = (old && old.progress) || {};
    if (np.step !== undefined && np.step !== op.step) {
      events.push({ type: 'progress', job: id, payload: { job: id, ...np }, id: '' });
    }
  }
  return events;
}

/**
 * Exponential back-off: next() gives base, base*factor, ... capped at max,
 * with optional +-jitter (a fraction; 0 by default so tests are exact).
 */
export class Backoff {
  constructor({ base = 1000, factor = 2, max = 30000, jitter = 0, random = Math.random } = {}) {
    Object.assign(this, { base, factor, max, jitter, random });
    this.attempt = 0;
  }
  next() {
    const d = Math.min(this.max, this.base * Math.pow(this.factor, this.attempt));
    this.attempt++;
    if (!this.jitter) return d;
    return Math.round(d * (1 - this.jitter + 2 * this.jitter * this.random()));
  }
  reset() { this.attempt = 0; }
}

/**
 * Keeps the page's single live connection.
 *   opts.url           the stream, '/api/v1/events'
 *   opts.EventSource   the constructor (window.EventSource; a fake in tests)
 *   opts.onEvent(ev)   decoded events (see decodeEvent)
 *   opts.poll()        async; fetches the job list and returns the events it
 *                      implies (diffJobs) — used while the stream is down
 *   opts.onStatus(s)   'connecting' | 'live' | 'polling' | 'stopped'
 *   opts.maxErrors     consecutive errors before giving up on EventSource (3)
 *   opts.timers        {setTimeout, clearTimeout} (injectable for tests)
 * While polling, the stream is retried every `retryEvery` polls.
 */
export class LiveConnection {
  constructor(opts) {
    this.o = {
      maxErrors: 3, retryEvery: 4,
      timers: { setTimeout: (f, ms) => setTimeout(f, ms), clearTimeout: (t) => clearTimeout(t) },
      onStatus: () => {}, ...opts,
    };
    this.backoff = this.o.backoff || new Backoff({ base: 1000, factor: 1.6, max: 30000 });
    this.es = null;
    this.errors = 0;
    this.status = 'stopped';
    this.timer = null;
    this.polls = 0;
    this.stopped = true;
  }

  _setStatus(s) { if (s !== this.status) { this.status = s; this.o.onStatus(s); } }

  start() {
    this.stopped = false;
    this._open();
  }

  stop() {
    this.stopped = true;
    if (this.es) { this.es.close(); this.es = null; }
    if (this.timer !== null) { this.o.timers.clearTimeout(this.timer); this.timer = null; }
    this._setStatus('stopped');
  }

  /**
   * Open the EventSource.  probe = true while polling: the poller keeps going,
   * and the first error closes the probe (we are already polling).
   */
  _open(probe = false) {
    if (this.stopped) return;
    if (!this.o.EventSource) { this._startPolling(); return; }
    if (!probe) this._setStatus('connecting');
    let es;
    try { es = new this.o.EventSource(this.o.url, { withCredentials: false }); }
    catch { if (!probe) this._startPolling(); return; }
    if (this.es) this.es.close();
    this.es = es;
    const handler = (msg) => {
      const ev = decodeEvent(msg.type, msg.data, msg.lastEventId || '');
      if (ev) this.o.onEvent(ev);
    };
    for (const t of EVENT_TYPES) es.addEventListener(t, handler);
    es.onopen = () => {
      if (this.es !== es) return;
      this.errors = 0;
      this.backoff.reset();
      if (this.timer !== null) { this.o.timers.clearTimeout(this.timer); this.timer = null; }
      this._setStatus('live');
      // Catch up on anything missed while we were not connected.
      if (this.o.onReconnect) this.o.onReconnect();
    };
    es.onerror = () => {
      if (this.es !== es) return;
      if (this.status === 'polling') {          // a failed probe: keep polling
        es.close();
        this.es = null;
        return;
      }
      this.errors++;
      // CLOSED (2): the browser gave up (HTTP error, wrong type); CONNECTING:
      // it is retrying by itself — allow a few tries before we poll instead.
      if (es.readyState === 2 || this.errors >= this.o.maxErrors) {
        es.close();
        this.es = null;
        this._startPolling();
      } else {
        this._setStatus('connecting');
      }
    };
  }

  _startPolling() {
    if (this.stopped) return;
    this._setStatus('polling');
    this.polls = 0;
    this._schedulePoll(this.backoff.next());
  }

  _schedulePoll(ms) {
    if (this.stopped) return;
    this.timer = this.o.timers.setTimeout(() => this._pollOnce(), ms);
  }

  async _pollOnce() {
    this.timer = null;
    if (this.stopped || this.status !== 'polling') return;
    this.polls++;
    // Now and then, try the stream again alongside the polling.
    if (this.o.EventSource && this.polls % this.o.retryEvery === 0 && !this.es) this._open(true);
    try {
      const events = await this.o.poll();
      if (this.stopped) return;
      for (const ev of events || []) this.o.onEvent(ev);
      this.pollFailures = 0;
      // Something is changing: keep polling briskly; quiet or failing: back off.
      if (events && events.length) this.backoff.reset();
    } catch {
      this.pollFailures = (this.pollFailures || 0) + 1;
    }
    if (this.status === 'polling') this._schedulePoll(this.backoff.next());
  }
}
