import test from 'node:test';
import assert from 'node:assert/strict';
import { SSEParser, decodeEvent, EventHub, applyEvent, diffJobs, Backoff, LiveConnection } from '../js/sse.js';

test('parser: the daemon wire format, with retry, ids and heartbeats', () => {
  const p = new SSEParser();
  const wire = 'retry: 3000\n\n' +
    'id: 1765560000123\nevent: progress\ndata: {"job":"A","step":120,"steps":1000}\n\n' +
    ': ping\n\n' +
    'id: 1765560000124\nevent: state\ndata: {"job":"A","state":"completed","error":null}\n\n';
  const evs = p.push(wire);
  assert.equal(evs.length, 2);
  assert.deepEqual(evs[0], { type: 'progress', data: '{"job":"A","step":120,"steps":1000}', id: '1765560000123', retry: 3000 });
  assert.equal(evs[1].type, 'state');
  assert.equal(evs[1].id, '1765560000124');
  assert.equal(p.comments, 1);
  assert.equal(p.retry, 3000);
});

test('parser: events split across chunks at any byte, CRLF and CR line ends', () => {
  const wire = 'event: log\r\ndata: {"job":"B","line":"step 1"}\r\n\r\nevent: log\rdata: {"job":"B","line":"step 2"}\r\r';
  for (let cut = 0; cut <= wire.length; cut++) {
    const p = new SSEParser();
    const evs = [...p.push(wire.slice(0, cut)), ...p.push(wire.slice(cut))];
    assert.equal(evs.length, 2, `cut at ${cut}`);
    assert.equal(JSON.parse(evs[1].data).line, 'step 2');
  }
  // One character at a time.
  const p = new SSEParser();
  const evs = [];
  for (const ch of wire) evs.push(...p.push(ch));
  assert.equal(evs.length, 2);
});

test('parser: multi-line data, default type, no-space values, unknown fields, unterminated tail', () => {
  const p = new SSEParser();
  const evs = p.push('data:first\ndata: second\nfoo: bar\n\nevent: x\n\ndata: tail');
  assert.equal(evs.length, 1, 'an event without data is not dispatched; the tail waits for its blank line');
  assert.deepEqual(evs[0], { type: 'message', data: 'first\nsecond', id: '', retry: null });
  assert.deepEqual(p.push('\n\n').map((e) => e.data), ['tail']);
  assert.deepEqual(p.end(), []);
  // ids are sticky; an id with NUL is ignored; a bad retry is ignored.
  const q = new SSEParser();
  const e2 = q.push('id: 7\ndata: a\n\ndata: b\n\nid: x\0y\nretry: soon\ndata: c\n\n');
  assert.deepEqual(e2.map((e) => e.id), ['7', '7', '7']);
  assert.equal(q.retry, null);
});

test('decodeEvent: only job events with JSON objects', () => {
  assert.deepEqual(decodeEvent('state', '{"job":"J1","state":"running"}', '5'),
    { type: 'state', job: 'J1', payload: { job: 'J1', state: 'running' }, id: '5' });
  assert.equal(decodeEvent('progress', '{"job":42,"step":1}').job, '42');
  assert.equal(decodeEvent('progress', 'not json'), null);
  assert.equal(decodeEvent('progress', '[1,2]'), null);
  assert.equal(decodeEvent('progress', '{"step":1}'), null, 'no job id');
  assert.equal(decodeEvent('message', '{"job":"J"}'), null, 'unknown type');
  assert.equal(decodeEvent('log', '{"job":"J","line":"x"}').payload.line, 'x');
  assert.equal(decodeEvent('deleted', '{"job":"J"}').type, 'deleted');
});

test('EventHub dispatches by type, wildcard and job; unsubscribe; a throwing listener does not stop others', () => {
  const errors = [];
  const hub = new EventHub((e) => errors.push(e.message));
  const seen = [];
  const offType = hub.on('progress', (ev) => seen.push('type:' + ev.job));
  hub.on('*', (ev) => seen.push('all:' + ev.type));
  hub.onJob('J2', () => { throw new Error('boom'); });
  const offJob = hub.onJob('J1', (ev) => seen.push('job:' + ev.type));
  hub.dispatch({ type: 'progress', job: 'J1', payload: {} });
  hub.dispatch({ type: 'state', job: 'J2', payload: {} });
  assert.deepEqual(seen, ['type:J1', 'all:progress', 'job:progress', 'all:state']);
  assert.deepEqual(errors, ['boom']);
  offType(); offJob();
  seen.length = 0;
  hub.dispatch({ type: 'progress', job: 'J1', payload: {} });
  assert.deepEqual(seen, ['all:progress']);
  hub.dispatch(null);
  assert.equal(hub.count, 3);
});

test('applyEvent merges progress and state without mutating the record', () => {
  const job = { id: 'J', state: 'queued', progress: null, name: 'n' };
  const a = applyEvent(job, { type: 'progress', job: 'J', payload: { job: 'J', step: 10, steps: 100, fraction: 0.1, eta_s: 9, observables: { kinetic_energy: 1 } } });
  assert.equal(job.state, 'queued');
  assert.equal(a.state, 'running', 'progress implies running');
  assert.deepEqual(a.progress, { step: 10, steps: 100, fraction: 0.1, eta_s: 9, observables: { kinetic_energy: 1 } });
  const b = applyEvent(a, { type: 'progress', job: 'J', payload: { job: 'J', step: 20, fraction: 0.2 } });
  assert.equal(b.progress.steps, 100, 'fields not in the event are kept');
  assert.equal(b.progress.step, 20);
  const c = applyEvent(b, { type: 'state', job: 'J', payload: { job: 'J', state: 'completed', error: null } });
  assert.equal(c.state, 'completed');
  assert.equal(c.progress.fraction, 1);
  const d = applyEvent(c, { type: 'progress', job: 'J', payload: { job: 'J', step: 20 } });
  assert.equal(d.state, 'completed', 'a late progress event does not resurrect a finished job');
  const e = applyEvent(undefined, { type: 'state', job: 'N', payload: { job: 'N', state: 'failed', error: 'NaN at step 3' } });
  assert.deepEqual(e, { id: 'N', state: 'failed', error: 'NaN at step 3' });
});

test('diffJobs: events that turn the known records into a fresh listing', () => {
  const prev = new Map([['A', { id: 'A', state: 'running', progress: { step: 5 } }], ['B', { id: 'B', state: 'queued' }]]);
  const evs = diffJobs(prev, [
    { id: 'A', state: 'running', progress: { step: 9, steps: 10 } },
    { id: 'B', state: 'queued' },
    { id: 'C', state: 'failed', error: 'x' },
  ]);
  assert.deepEqual(evs.map((e) => `${e.type}:${e.job}`), ['progress:A', 'state:C']);
  assert.equal(evs[0].payload.step, 9);
  assert.deepEqual(diffJobs(new Map([['A', { id: 'A', state: 'running', progress: { step: 9 } }]]), [{ id: 'A', state: 'running', progress: { step: 9 } }]), []);
});

test('Backoff grows by the factor up to the cap, and resets', () => {
  const b = new Backoff({ base: 100, factor: 2, max: 1000 });
  assert.deepEqual([1, 2, 3, 4, 5, 6].map(() => b.next()), [100, 200, 400, 800, 1000, 1000]);
  b.reset();
  assert.equal(b.next(), 100);
  const j = new Backoff({ base: 1000, factor: 1, max: 1000, jitter: 0.5, random: () => 1 });
  assert.equal(j.next(), 1500);
});

// A fake EventSource and fake timers to drive LiveConnection.
class FakeES {
  static all = [];
  constructor(url) { this.url = url; this.readyState = 0; this.listeners = {}; this.closed = false; FakeES.all.push(this); }
  addEventListener(t, fn) { (this.listeners[t] ||= []).push(fn); }
  close() { this.closed = true; this.readyState = 2; }
  open() { this.readyState = 1; this.onopen && this.onopen(); }
  fail(state = 0) { this.readyState = state; this.onerror && this.onerror(); }
  send(type, data, id = '') { for (const fn of this.listeners[type] || []) fn({ type, data, lastEventId: id }); }
}
function fakeTimers() {
  const q = [];
  return {
    q,
    setTimeout: (f, ms) => { const t = { f, ms }; q.push(t); return t; },
    clearTimeout: (t) => { const k = q.indexOf(t); if (k >= 0) q.splice(k, 1); },
    async runNext() { const t = q.shift(); if (t) await t.f(); return t; },
  };
}

test('LiveConnection: one EventSource, events decoded, status reported', () => {
  FakeES.all = [];
  const got = [], status = [];
  const lc = new LiveConnection({ url: '/api/v1/events', EventSource: FakeES, onEvent: (e) => got.push(e), onStatus: (s) => status.push(s), poll: async () => [], timers: fakeTimers() });
  lc.start();
  assert.equal(FakeES.all.length, 1);
  assert.equal(FakeES.all[0].url, '/api/v1/events');
  FakeES.all[0].open();
  FakeES.all[0].send('progress', '{"job":"A","step":3}', '11');
  FakeES.all[0].send('progress', 'garbage');
  assert.deepEqual(got.map((e) => [e.job, e.payload.step, e.id]), [['A', 3, '11']]);
  // A transient error: the browser retries by itself; no new EventSource.
  FakeES.all[0].fail(0);
  assert.equal(FakeES.all.length, 1);
  FakeES.all[0].open();
  assert.deepEqual(status, ['connecting', 'live', 'connecting', 'live']);
  lc.stop();
  assert.ok(FakeES.all[0].closed);
  assert.equal(status.at(-1), 'stopped');
});

test('LiveConnection: falls back to polling with back-off when the stream is refused, and retries the stream', async () => {
  FakeES.all = [];
  const timers = fakeTimers();
  const got = [], status = [];
  let polls = 0, failNext = false;
  const lc = new LiveConnection({
    url: '/e', EventSource: FakeES, timers, retryEvery: 3,
    backoff: new Backoff({ base: 100, factor: 2, max: 1000 }),
    onEvent: (e) => got.push(e), onStatus: (s) => status.push(s),
    poll: async () => { polls++; if (failNext) throw new Error('down'); return polls === 1 ? [{ type: 'state', job: 'A', payload: { job: 'A', state: 'running' } }] : []; },
  });
  lc.start();
  FakeES.all[0].fail(2);                          // CLOSED: e.g. a 401 or 5xx answer
  assert.ok(FakeES.all[0].closed);
  assert.equal(status.at(-1), 'polling');
  assert.equal(timers.q[0].ms, 100);
  await timers.runNext();                          // poll 1: a change -> back-off reset
  assert.equal(got.length, 1);
  assert.equal(timers.q[0].ms, 100);
  failNext = true;
  await timers.runNext();                          // poll 2 fails -> longer wait
  assert.equal(timers.q[0].ms, 200);
  await timers.runNext();                          // 3rd tick: polls, and probes the stream
  assert.equal(polls, 3);
  assert.equal(FakeES.all.length, 2);
  assert.equal(status.at(-1), 'polling', 'a probe does not change the status');
  FakeES.all[1].fail(0);                           // the probe fails: closed at once, polling goes on
  assert.ok(FakeES.all[1].closed);
  assert.equal(timers.q.length, 1);
  await timers.runNext(); await timers.runNext();  // ticks 4, 5
  await timers.runNext();                          // tick 6: a new probe, which opens
  assert.equal(FakeES.all.length, 3);
  FakeES.all[2].open();
  assert.equal(status.at(-1), 'live');
  assert.equal(timers.q.length, 0, 'no poll while live');
  // Repeated transient errors (maxErrors) also switch to polling.
  FakeES.all[2].fail(0); FakeES.all[2].fail(0);
  assert.equal(status.at(-1), 'connecting');
  FakeES.all[2].fail(0);
  assert.equal(status.at(-1), 'polling');
  assert.ok(FakeES.all[2].closed);
  lc.stop();
  assert.equal(timers.q.length, 0);
});

test('LiveConnection without EventSource polls from the start', async () => {
  const timers = fakeTimers();
  let polls = 0;
  const lc = new LiveConnection({ url: '/e', EventSource: undefined, timers, onEvent: () => {}, poll: async () => { polls++; return []; } });
  lc.start();
  assert.equal(lc.status, 'polling');
  await timers.runNext();
  await timers.runNext();
  assert.equal(polls, 2);
  lc.stop();
});
