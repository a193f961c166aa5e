// The spflowd web page: queue, submit and job views, the field-slice viewer.
// DOM code only; the logic it relies on lives in the sibling modules that
// node --test covers (sse, format, pointer, highlight, colormap, slice, plots).
//
// Routing is by hash: #/ (queue), #/submit, #/job/<id>.  One EventSource for
// the whole page (LiveConnection), opened after sign-in.

import uPlot from '../vendor/uPlot.esm.js';
import { Client, AuthError, HttpError } from './api.js';
import { LiveConnection, EventHub, applyEvent, diffJobs } from './sse.js';
import * as fmt from './format.js';
import { placeErrors, parseWithPositions, JsonSyntaxError, offsetToLineCol } from './pointer.js';
import { highlightLines, badLines } from './highlight.js';
import { plotPanels, xName, SeriesStore, SERIES_COLORS } from './plots.js';
import { sliceToRGBA, colorbarRGBA } from './colormap.js';
import {
  decodeSlice, sliceCircles, sliceFields, COMPONENTS, gridSize, boxSize, snapshotSteps, valueAtPixel, AXES,
} from './slice.js';

// ---- small DOM helpers -----------------------------------------------------

const $ = (id) => document.getElementById(id);

/** Create an element: h('a', {href: '#', class: 'x'}, 'text', child). */
function h(tag, attrs = {}, ...kids) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === null || v === undefined || v === false) continue;
    if (k === 'class') el.className = v;
    else if (k === 'dataset') Object.assign(el.dataset, v);
    else if (k.startsWith('on')) el.addEventListener(k.slice(2), v);
    else el.setAttribute(k, v === true ? '' : String(v));
  }
  for (const c of kids.flat()) if (c !== null && c !== undefined && c !== false) el.append(c);
  return el;
}

let flashTimer = null;
function flash(msg, kind = 'error') {
  const el = $('flash');
  el.textContent = msg;
  el.className = 'flash' + (kind === 'info' ? ' info' : '');
  el.setAttribute('role', kind === 'info' ? 'status' : 'alert');
  el.hidden = false;
  clearTimeout(flashTimer);
  flashTimer = setTimeout(() => { el.hidden = true; }, kind === 'info' ? 4000 : 9000);
}

function errText(e) {
  if (e instanceof HttpError && e.problem) {
    const p = e.problem;
    const fields = Array.isArray(p.errors) ? p.errors.map((x) => `${x.pointer || '(document)'}: ${x.detail}`).join('; ') : '';
    return `${p.title || 'Error'}: ${fields || p.detail || ''}`.trim();
  }
  return e && e.message ? e.message : String(e);
}

function setBar(bar, job) {
  const f = fmt.progressFraction(job.progress, job.state);
  bar.dataset.state = job.state || '';
  bar.setAttribute('aria-valuenow', String(Math.round(f * 100)));
  bar.setAttribute('aria-valuetext', fmt.progressText(job.progress, job.state));
  bar.firstElementChild.style.width = `${(f * 100).toFixed(2)}%`;
}

function badge(el, st) {
  el.textContent = st || '—';
  el.dataset.state = st || '';
}

function jobMode(job) { return job.mode || (job.spec && job.spec.mode) || '—'; }
function jobName(job) { return job.name || (job.spec && job.spec.name) || '(unnamed)'; }

// ---- application state -----------------------------------------------------

const app = {
  authed: false,
  jobs: new Map(),          // id -> job record (list form, spec when known)
  rows: new Map(),          // id -> queue row elements
  filter: '',
  nextCursor: null,
  page: null,               // the open JobPage, if any
  examples: null,
  submitErrors: [],         // last problems from the daemon, re-placed as the text changes
};

const hub = new EventHub((e) => console.error('event handler failed', e));
const client = new Client({ onAuthRequired: () => showLogin() });
let live = null;

// ---- sign-in ---------------------------------------------------------------

function showLogin(message) {
  app.authed = false;
  if (live) { live.stop(); live = null; }
  if (app.page) { app.page.destroy(); app.page = null; }
  for (const v of document.querySelectorAll('.view')) v.hidden = v.id !== 'view-login';
  $('logout').hidden = true;
  const err = $('login-error');
  err.hidden = !message;
  err.textContent = message || '';
  $('token').focus();
}

async function onLoginSubmit(ev) {
  ev.preventDefault();
  const input = $('token');
  const token = input.value;
  const err = $('login-error');
  err.hidden = true;
  try {
    await client.login(token);
    input.value = '';                       // the token leaves memory with the form
    await onAuthed();
  } catch (e) {
    input.value = '';
    err.textContent = e instanceof AuthError ? 'The daemon refused this token.' : `Sign-in failed: ${errText(e)}`;
    err.hidden = false;
    input.focus();
  }
}

async function onAuthed() {
  app.authed = true;
  $('logout').hidden = false;
  startLive();
  await route();
}

async function logout() {
  try { await client.logout(); } catch { /* the cookie goes either way */ }
  app.jobs.clear();
  showLogin();
}

// ---- live updates ----------------------------------------------------------

function startLive() {
  if (live) return;
  let first = true;
  live = new LiveConnection({
    url: '/api/v1/events',
    EventSource: window.EventSource,
    onEvent: (ev) => hub.dispatch(ev),
    onStatus: (s) => {
      const el = $('conn');
      el.dataset.status = s;
      el.textContent = { live: 'live', polling: 'polling', connecting: 'connecting…', stopped: 'offline' }[s] || s;
      el.title = s === 'polling' ? 'The event stream is down; polling the daemon with back-off' : '';
    },
    onReconnect: () => {
      if (first) { first = false; return; }
      refreshAfterGap();
    },
    poll: async () => {
      const items = await client.allJobs({ max: 400 });
      // Diff first (new jobs give state events), then remember the new records
      // so the handlers need not fetch them one by one.
      const evs = diffJobs(app.jobs, items);
      for (const j of items) if (!app.jobs.has(String(j.id))) app.jobs.set(String(j.id), j);
      if (app.page) app.page.pollRefresh();
      return evs;
    },
  });
  live.start();
}

/** After the stream was down: reload what is on screen. */
function refreshAfterGap() {
  if (!$('view-queue').hidden) loadQueue();
  if (app.page) app.page.pollRefresh();
}

/** A job is gone (deleted here or elsewhere): drop its record and row. */
function forgetJob(id) {
  app.jobs.delete(id);
  const row = app.rows.get(id);
  if (row) { row.tr.remove(); app.rows.delete(id); updateQueueCount(); }
}

const pendingFetch = new Set();
hub.on('*', async (ev) => {
  const id = ev.job;
  let job = app.jobs.get(id);
  if (!job && ev.type === 'deleted') return;
  if (!job) {
    if (pendingFetch.has(id)) return;
    pendingFetch.add(id);
    try { job = await client.job(id); } catch { pendingFetch.delete(id); return; }
    pendingFetch.delete(id);
    app.jobs.set(id, job);
    upsertRow(job);
    return;
  }
  if (ev.type === 'log') return;
  if (ev.type === 'deleted') { forgetJob(id); return; }
  job = applyEvent(job, ev);
  app.jobs.set(id, job);
  upsertRow(job);
});

// ---- queue view ------------------------------------------------------------

// List items carry no spec; when they carry no mode either, fetch each job's
// record once (a few at a time) to fill in the Mode column.
const detailQueue = [];
const detailWanted = new Set();
let detailActive = 0;
function fetchDetail(id) {
  if (detailWanted.has(id)) return;
  detailWanted.add(id);
  detailQueue.push(id);
  pumpDetails();
}
function pumpDetails() {
  while (detailActive < 4 && detailQueue.length) {
    const id = detailQueue.shift();
    detailActive++;
    client.job(id).then((full) => {
      const known = app.jobs.get(id);
      const merged = known ? { ...known, spec: full.spec, mode: full.mode } : full;
      app.jobs.set(id, merged);
      const row = app.rows.get(id);
      if (row) row.mode.textContent = jobMode(merged);
    }).catch(() => {}).finally(() => { detailActive--; pumpDetails(); });
  }
}

/** Sort key, newest largest: creation time, then the id (ULIDs sort by time too). */
function jobOrderKey(job) { return `${job.created_at || ''}|${job.id}`; }

function matchesFilter(job) { return !app.filter || job.state === app.filter; }

async function loadQueue(append = false) {
  try {
    const page = await client.listJobs({ state: app.filter || undefined, limit: 50, cursor: append ? app.nextCursor : undefined });
    if (!append) {
      $('jobs-body').replaceChildren();
      app.rows.clear();
    }
    for (const j of page.items || []) {
      const id = String(j.id);
      const known = app.jobs.get(id);
      const merged = known && known.spec ? { ...j, spec: known.spec } : j;
      app.jobs.set(id, merged);
      upsertRow(merged, true);
    }
    app.nextCursor = page.next_cursor || null;
    $('jobs-more').hidden = !app.nextCursor;
    updateQueueCount();
  } catch (e) {
    if (!(e instanceof AuthError)) flash(`Could not list jobs: ${errText(e)}`);
  }
}

function updateQueueCount() {
  const n = app.rows.size;
  $('jobs-empty').hidden = n > 0;
  $('jobs-table').hidden = n === 0;
  $('queue-count').textContent = `${n} job${n === 1 ? '' : 's'}${app.nextCursor ? ' (more below)' : ''}`;
}

/** Add or update one queue row; new jobs go on top (newest first) unless appended from a list page. */
function upsertRow(job, appendAtEnd = false) {
  const id = String(job.id);
  let row = app.rows.get(id);
  if (!matchesFilter(job)) {
    if (row) { row.tr.remove(); app.rows.delete(id); updateQueueCount(); }
    return;
  }
  if (!row) {
    const link = h('a', { href: `#/job/${encodeURIComponent(id)}` });
    const idEl = h('span', { class: 'id' }, fmt.shortId(id));
    const stateEl = h('span', { class: 'badge' });
    const bar = h('div', { class: 'bar', role: 'progressbar', 'aria-valuemin': 0, 'aria-valuemax': 100 }, h('div', { class: 'fill' }));
    const text = h('div', { class: 'progress-text' });
    const mode = h('td');
    const created = h('td', { class: 'small' });
    const tr = h('tr', { dataset: { job: id } },
      h('td', { class: 'name' }, link, idEl), mode, h('td', {}, stateEl), h('td', {}, bar, text), created);
    row = { tr, link, stateEl, bar, text, mode, created };
    app.rows.set(id, row);
    const body = $('jobs-body');
    if (appendAtEnd) body.append(tr);
    else {
      // Newest first: before the first row that is older than this job.
      const key = jobOrderKey(job);
      const older = [...app.rows.entries()].find(([oid, r]) => oid !== id && r.tr.isConnected && jobOrderKey(app.jobs.get(oid) || { id: oid }) < key);
      if (older) body.insertBefore(tr, older[1].tr); else body.append(tr);
    }
    updateQueueCount();
  }
  row.link.textContent = jobName(job);
  row.mode.textContent = jobMode(job);
  if (!job.mode && !job.spec) fetchDetail(id);
  badge(row.stateEl, job.state);
  setBar(row.bar, job);
  row.bar.setAttribute('aria-label', `Progress of ${jobName(job)}`);
  row.text.textContent = fmt.progressText(job.progress, job.state);
  row.created.textContent = fmt.formatTimestamp(job.created_at);
}

// ---- submit view -------------------------------------------------------------

async function showSubmit() {
  if (!app.examples) {
    try {
      const list = await client.examples();
      app.examples = Array.isArray(list) ? list : [];
    } catch (e) {
      if (e instanceof AuthError) return;
      // Not cached: the next visit asks again.
      flash(`Could not load examples: ${errText(e)}`);
    }
    const shown = app.examples || [];
    const sel = $('example');
    sel.replaceChildren(h('option', { value: '' }, shown.length ? '(choose an example)' : '(no examples)'));
    shown.forEach((ex, k) => sel.append(h('option', { value: String(k) }, ex.name)));
    if (shown.length && !$('spec').value.trim()) {
      sel.value = '0';
      loadExample(0);
    }
  }
  renderEditor();
}

function loadExample(k) {
  const ex = app.examples && app.examples[k];
  if (!ex) return;
  $('spec').value = JSON.stringify(ex.spec, null, 2) + '\n';
  app.submitErrors = [];
  app.showSyntax = false;
  setSubmitStatus('');
  renderEditor();
}

function setSubmitStatus(text, kind = '') {
  const el = $('submit-status');
  el.textContent = text;
  el.className = 'status' + (kind ? ' ' + kind : '');
}

/** The problems to show for the current text: local syntax error, else the daemon's errors placed by pointer. */
function currentProblems() {
  const text = $('spec').value;
  try {
    parseWithPositions(text);
  } catch (e) {
    if (e instanceof JsonSyntaxError) {
      const lc = offsetToLineCol(text, e.offset);
      return { syntax: true, placed: [{ pointer: '', detail: `JSON syntax: ${e.message}`, start: e.offset, end: e.offset + 1, line: lc.line, col: lc.col, exact: true }] };
    }
    throw e;
  }
  return { syntax: false, placed: placeErrors(text, app.submitErrors) };
}

let editorFrame = 0;
function scheduleEditor() {
  if (editorFrame) return;
  editorFrame = requestAnimationFrame(() => { editorFrame = 0; renderEditor(); });
}

function renderEditor() {
  const text = $('spec').value;
  // Before the first Validate, say nothing; afterwards keep the problems on
  // their fields as the text changes (pointers are re-placed on every edit).
  const problems = app.submitErrors.length || app.showSyntax ? currentProblems() : { syntax: false, placed: [] };
  const placed = problems.placed;

  // Backdrop: the same text, transparent, with marks and the messages at line ends.
  const lines = highlightLines(text, placed);
  const frag = document.createDocumentFragment();
  lines.forEach((l, k) => {
    for (const p of l.pieces) {
      if (p.mark) frag.append(h('mark', { class: p.mark === 'exact' ? '' : 'inexact' }, p.text));
      else frag.append(p.text);
    }
    if (l.notes.length) frag.append(h('span', { class: 'note', dataset: { line: l.line } }, '◀ ' + l.notes.join(' · ')));
    if (k < lines.length - 1) frag.append('\n');
  });
  frag.append('\n');
  $('backdrop').replaceChildren(frag);

  // Gutter: line numbers, error lines marked.
  const bad = badLines(placed);
  const g = document.createDocumentFragment();
  for (let k = 1; k <= lines.length; k++) {
    g.append(h('div', { class: bad.has(k) ? 'ln bad' : 'ln', title: bad.has(k) ? 'this line has a problem' : null }, String(k)));
  }
  $('gutter').replaceChildren(g);
  syncScroll();

  // The list beside the editor.
  const list = $('errors-list');
  list.replaceChildren(...placed.map((e, i) => h('li', { dataset: { pointer: e.pointer, line: e.line } },
    h('button', { type: 'button', onclick: () => selectRange(e) }, e.pointer || '(document)'),
    h('span', { class: 'where' }, `line ${e.line}, col ${e.col}${e.exact ? '' : ' (nearest present field)'}`),
    h('span', { class: 'detail', id: `err-${i}` }, e.detail))));
  $('errors-none').hidden = placed.length > 0;
  $('errors-none').textContent = 'Validate to check the spec against the daemon\'s schema.';
}

function syncScroll() {
  const ta = $('spec');
  $('backdrop').style.transform = `translate(${-ta.scrollLeft}px, ${-ta.scrollTop}px)`;
  const g = $('gutter');
  if (g.firstElementChild) g.firstElementChild.style.marginTop = `${-ta.scrollTop}px`;
}

function selectRange(e) {
  const ta = $('spec');
  ta.focus();
  ta.setSelectionRange(e.start, Math.max(e.start, e.end));
  // Scroll the line into view: line height is fixed by the CSS.
  const lh = parseFloat(getComputedStyle(ta).lineHeight) || 20;
  const top = (e.line - 1) * lh;
  if (top < ta.scrollTop || top > ta.scrollTop + ta.clientHeight - 2 * lh) ta.scrollTop = Math.max(0, top - ta.clientHeight / 3);
  syncScroll();
}

/**
 * Validate with the daemon (dry run).  Returns true when the spec is valid.
 * On 422 the errors are kept by pointer and drawn at their fields.
 */
async function validate() {
  app.showSyntax = true;
  const text = $('spec').value;
  const local = currentProblems();
  if (local.syntax) {
    app.submitErrors = [];
    renderEditor();
    setSubmitStatus('Not valid JSON: nothing was sent.', 'bad');
    return false;
  }
  setSubmitStatus('Validating…');
  try {
    await client.submit(text, { dryRun: true });
    app.submitErrors = [];
    renderEditor();
    setSubmitStatus('Valid.', 'ok');
    return true;
  } catch (e) {
    if (e instanceof AuthError) return false;
    if (e instanceof HttpError && e.problem && Array.isArray(e.problem.errors) && e.problem.errors.length) {
      app.submitErrors = e.problem.errors;
      renderEditor();
      const n = e.problem.errors.length;
      setSubmitStatus(`${n} problem${n === 1 ? '' : 's'}: fix the marked field${n === 1 ? '' : 's'}. Nothing was submitted.`, 'bad');
    } else {
      app.submitErrors = e instanceof HttpError && e.problem ? [{ pointer: '', detail: errText(e) }] : [];
      renderEditor();
      setSubmitStatus(`Rejected: ${errText(e)}`, 'bad');
    }
    return false;
  }
}

async function submit() {
  const btn = $('submit');
  btn.disabled = true;
  try {
    if (!(await validate())) return;
    setSubmitStatus('Submitting…');
    // One key per press: a retried request cannot create the job twice.
    const key = globalThis.crypto && crypto.randomUUID ? crypto.randomUUID() : `${Date.now()}-${Math.random()}`;
    const job = await client.submit($('spec').value, { idempotencyKey: key });
    app.jobs.set(String(job.id), job);
    setSubmitStatus(`Submitted ${jobName(job)}.`, 'ok');
    flash(`Submitted “${jobName(job)}” (${job.id}).`, 'info');
    location.hash = `#/job/${encodeURIComponent(job.id)}`;
  } catch (e) {
    if (e instanceof AuthError) return;
    if (e instanceof HttpError && e.problem && Array.isArray(e.problem.errors)) {
      app.submitErrors = e.problem.errors;
      renderEditor();
    }
    setSubmitStatus(`Not submitted: ${errText(e)}`, 'bad');
  } finally {
    btn.disabled = false;
  }
}

// ---- job view ----------------------------------------------------------------

class JobPage {
  constructor(id) {
    this.id = id;
    this.job = app.jobs.get(id) || { id };
    this.store = new SeriesStore();
    this.plots = [];          // [{panel, u, el}]
    this.names = [];
    this.files = [];
    this.logLines = [];
    this.frame = 0;
    this.filesTimer = null;
    this.lastFilesAt = 0;
    this.slice = null;
    this.obsUpTo = null;      // highest step of the rows fetched with GET /observables
    this.lastObsAt = 0;
    this.unsub = hub.onJob(id, (ev) => this.onEvent(ev));
    this.onResize = () => this.resizePlots();
    window.addEventListener('resize', this.onResize);
    this.dead = false;
    this.setupControls();
    this.load();
  }

  destroy() {
    this.dead = true;
    this.unsub();
    window.removeEventListener('resize', this.onResize);
    for (const p of this.plots) p.u.destroy();
    this.plots = [];
    clearTimeout(this.filesTimer);
    if (this.frame) cancelAnimationFrame(this.frame);
    for (const [el, type, fn] of this.listeners || []) el.removeEventListener(type, fn);
  }

  listen(el, type, fn) {
    (this.listeners ||= []).push([el, type, fn]);
    el.addEventListener(type, fn);
  }

  /** The view's elements are shared by all jobs: clear what the last one left. */
  resetView() {
    $('job-title').textContent = jobName(this.job);
    $('plots').replaceChildren(h('p', { class: 'muted', id: 'plots-empty' }, 'Loading…'));
    $('job-log').textContent = '';
    $('files-body').replaceChildren();
    $('files-empty').hidden = true;
    $('resume-steps').value = '';
    const canvas = $('slice-canvas');
    canvas.width = 256; canvas.height = 256;
    delete canvas.dataset.drawn;
    const cb = $('cbar');
    cb.getContext('2d').clearRect(0, 0, cb.width, cb.height);
    $('cbar-max').textContent = '';
    $('cbar-min').textContent = '';
    $('slice-meta').textContent = 'Choose a field and press Draw.';
    $('slice-hover').textContent = '';
  }

  async load() {
    this.resetView();
    this.renderHeader();
    try {
      const job = await client.job(this.id);
      if (this.dead) return;
      this.job = job;
      app.jobs.set(this.id, job);
    } catch (e) {
      if (!(e instanceof AuthError)) flash(`Could not load job ${this.id}: ${errText(e)}`);
      return;
    }
    this.renderHeader();
    this.setupSliceControls();
    await Promise.all([this.loadObservables(), this.loadLog(), this.loadFiles()]);
    if (this.dead) return;
    if (this.job.state !== 'queued' && (this.job.progress || this.job.state === 'completed')) this.drawSlice(true);
  }

  /** Called by the polling fallback and after a reconnect. */
  async pollRefresh() {
    if (this.dead) return;
    try {
      const job = await client.job(this.id);
      if (this.dead) return;
      const before = this.job.state;
      this.job = job;
      this.renderHeader();
      await this.loadObservables();
      await this.loadLog();
      if (before !== job.state) await this.loadFiles();
    } catch { /* the poller reports */ }
  }

  onEvent(ev) {
    if (this.dead) return;
    if (ev.type === 'log') { this.appendLog(ev.payload.line); return; }
    if (ev.type === 'deleted') {
      if (!this.deletedHere) flash(`“${jobName(this.job)}” was deleted.`, 'info');
      location.hash = '#/';
      return;
    }
    const before = this.job.state;
    this.job = applyEvent(this.job, ev);
    this.renderHeader();
    if (ev.type === 'progress') {
      const p = ev.payload;
      if (p.observables) {
        this.store.addRow(p.step, p.time, p.observables);
        this.ensurePanels();
        this.schedulePlot();
      }
      // Progress events carry a sample of the rows; fetch the rows in between now and then.
      if (Date.now() - this.lastObsAt > 3000) this.loadObservables();
      // Snapshots and files appear while running: refresh them now and then.
      if (Date.now() - this.lastFilesAt > 10000) { this.loadFiles(); this.refreshRecord(); }
    } else if (ev.type === 'state' && before !== this.job.state) {
      this.refreshRecord();
      this.loadFiles();
      this.loadObservables();
      if (fmt.isTerminal(this.job.state)) {
        this.loadLog();
        if (this.job.state === 'completed') this.drawSlice(true);
      }
    }
  }

  /** The record carries what events do not (timestamps, has_checkpoint, snapshots). */
  refreshRecord() {
    client.job(this.id).then((job) => {
      if (this.dead) return;
      this.job = job;
      app.jobs.set(this.id, job);
      this.renderHeader();
      this.updateSnapshots();
    }).catch(() => {});
  }

  setupControls() {
    this.listen($('job-cancel'), 'click', () => this.act('cancel'));
    this.listen($('job-resume'), 'click', () => this.act('resume'));
    this.listen($('job-delete'), 'click', () => this.act('delete'));
    this.listen($('slice-form'), 'submit', (e) => { e.preventDefault(); this.drawSlice(); });
    for (const id of ['slice-field', 'slice-component', 'slice-step', 'slice-particles']) {
      this.listen($(id), 'change', () => { this.updateComponentState(); this.drawSlice(); });
    }
    this.listen($('slice-axis'), 'change', () => { this.updateIndexRange(); this.drawSlice(); });
    this.listen($('slice-index'), 'input', () => { $('slice-index-out').value = $('slice-index').value; this.scheduleSlice(); });
    this.listen($('slice-canvas'), 'mousemove', (e) => this.hover(e));
    this.listen($('slice-canvas'), 'mouseleave', () => { $('slice-hover').textContent = ''; });
  }

  async act(what) {
    const j = this.job;
    try {
      if (what === 'cancel') {
        this.job = { ...this.job, ...(await client.cancel(j.id)) };
        flash(`Cancel requested for “${jobName(j)}”.`, 'info');
      } else if (what === 'resume') {
        const steps = $('resume-steps').value;
        this.job = { ...this.job, ...(await client.resume(j.id, steps || undefined)) };
        flash(`“${jobName(j)}” queued to resume.`, 'info');
      } else if (what === 'delete') {
        if (!window.confirm(`Delete “${jobName(j)}” and all its files?`)) return;
        await client.remove(j.id);
        forgetJob(String(j.id));
        this.deletedHere = true;
        flash(`Deleted “${jobName(j)}”.`, 'info');
        location.hash = '#/';
        return;
      }
      app.jobs.set(String(j.id), this.job);
      upsertRow(this.job);
      this.renderHeader();
    } catch (e) {
      if (!(e instanceof AuthError)) flash(`${what} failed: ${errText(e)}`);
    }
  }

  renderHeader() {
    const j = this.job;
    $('job-title').textContent = jobName(j);
    badge($('job-state'), j.state);
    $('job-mode').textContent = `${jobMode(j)} · ${j.id}`;
    setBar($('job-bar'), j);
    const p = j.progress || {};
    $('job-progress-text').textContent = fmt.progressText(j.progress, j.state);
    const err = $('job-error');
    err.hidden = !j.error;
    err.textContent = j.error ? `Error: ${j.error}` : '';
    $('job-cancel').disabled = !fmt.canCancel(j.state);
    const resumable = fmt.canResume(j.state) && j.has_checkpoint !== false;
    $('job-resume').disabled = !resumable;
    $('resume-steps').disabled = !resumable;
    $('job-resume').title = j.has_checkpoint === false ? 'no checkpoint to resume from' : '';
    $('job-delete').disabled = !(fmt.canDelete(j.state) || j.state === 'interrupted');
    // A resumed run continues from its checkpoint: the new end must lie beyond it.
    if (p.step !== undefined && p.step !== null) $('resume-steps').min = String(Number(p.step) + 1);
    if (j.spec && j.spec.steps) {
      $('resume-steps').placeholder = `steps (${j.spec.steps})`;
      $('resume-steps').title = `Run up to this step (now ${j.spec.steps}); empty keeps it`;
    }
    const facts = [
      ['Created', fmt.formatTimestamp(j.created_at)],
      ['Started', fmt.formatTimestamp(j.started_at)],
      ['Finished', fmt.formatTimestamp(j.finished_at)],
      ['Run time', fmt.formatDuration(fmt.elapsedSeconds(j.started_at, j.finished_at))],
      ['Step', p.step !== undefined ? `${fmt.formatCount(p.step)} / ${fmt.formatCount(p.steps ?? (j.spec && j.spec.steps))}` : '—'],
      ['Sim. time', p.time !== undefined ? fmt.formatValue(p.time) : '—'],
      ['Speed', fmt.formatRate(p.steps_per_s)],
      ['ETA', j.state === 'running' ? fmt.formatDuration(p.eta_s) : '—'],
      ['Priority', j.priority ?? '—'],
      ['Attempt', j.attempt ?? '—'],
    ];
    $('job-facts').replaceChildren(...facts.map(([k, v]) => h('div', {}, h('dt', {}, k), h('dd', {}, String(v)))));
  }

  // -- plots

  /** Fetch the rows after the last fetched one (all of them the first time). */
  async loadObservables() {
    if (this.obsLoading) { this.obsAgain = true; return; }
    this.obsLoading = true;
    this.lastObsAt = Date.now();
    try {
      const ans = await client.observables(this.id, this.obsUpTo !== null ? { sinceStep: this.obsUpTo } : {});
      if (this.dead) return;
      this.store.load(ans);
      const steps = ans && ans.columns && ans.columns.step;
      if (Array.isArray(steps) && steps.length) this.obsUpTo = Math.max(this.obsUpTo ?? -Infinity, ...steps.map(Number));
      this.ensurePanels();
      this.schedulePlot();
    } catch (e) {
      if (!(e instanceof AuthError) && !(e instanceof HttpError && e.status === 404)) console.warn('observables', e);
    } finally {
      this.obsLoading = false;
      if (this.obsAgain && !this.dead) { this.obsAgain = false; this.loadObservables(); }
    }
  }

  ensurePanels() {
    const names = [...this.store.names];
    const panels = plotPanels(jobMode(this.job), names);
    const key = panels.map((p) => p.id + ':' + p.series.join(',')).join('|');
    if (key === this.panelKey) return;
    this.panelKey = key;
    for (const p of this.plots) p.u.destroy();
    this.plots = [];
    const box = $('plots');
    box.replaceChildren();
    if (!panels.length) { box.append(h('p', { class: 'muted', id: 'plots-empty' }, 'No observables yet.')); return; }
    const x = xName(names);
    this.xname = x;
    for (const panel of panels) {
      const el = h('div', { class: 'plot', id: `plot-${panel.id}`, dataset: { series: panel.series.join(',') } });
      box.append(el);
      const width = Math.max(300, el.clientWidth - 10);
      const opts = {
        title: panel.title,
        width, height: 220,
        scales: { x: { time: false } },
        series: [
          { label: x, value: (u, v) => fmt.formatValue(v) },
          ...panel.series.map((n, i) => ({ label: n, stroke: SERIES_COLORS[i % SERIES_COLORS.length], width: 1.5, spanGaps: true, value: (u, v) => fmt.formatValue(v) })),
        ],
        axes: [
          { label: x, values: (u, vals) => vals.map((v) => fmt.formatTick(v, vals)) },
          {
            values: (u, vals) => vals.map((v) => fmt.formatTick(v, vals)),
            // Wide enough for the longest tick label (about 7 px per character at 12 px).
            size: (u, vals) => 18 + 7 * Math.max(3, ...(vals || []).map((t) => String(t).length)),
          },
        ],
      };
      const u = new uPlot(opts, this.store.data(x, panel.series), el);
      this.plots.push({ panel, u, el });
    }
  }

  schedulePlot() {
    if (this.frame) return;
    this.frame = requestAnimationFrame(() => {
      this.frame = 0;
      for (const p of this.plots) {
        const data = this.store.data(this.xname, p.panel.series);
        p.u.setData(data);
        // The legend shows the latest values unless the cursor is over the plot.
        if (!(p.u.cursor.left >= 0) && data[0].length) p.u.setLegend({ idx: data[0].length - 1 });
      }
    });
  }

  resizePlots() {
    for (const p of this.plots) p.u.setSize({ width: Math.max(300, p.el.clientWidth - 10), height: 220 });
  }

  // -- log and files

  async loadLog() {
    try {
      const text = await client.log(this.id, 200);
      if (this.dead) return;
      this.logLines = String(text || '').split('\n');
      if (this.logLines.length && this.logLines[this.logLines.length - 1] === '') this.logLines.pop();
      this.renderLog(true);
    } catch (e) {
      if (!(e instanceof AuthError)) $('job-log').textContent = `(no log: ${errText(e)})`;
    }
  }

  appendLog(line) {
    this.logLines.push(String(line));
    if (this.logLines.length > 2000) this.logLines.splice(0, this.logLines.length - 2000);
    this.renderLog(false);
  }

  renderLog(force) {
    const pre = $('job-log');
    const atBottom = pre.scrollTop + pre.clientHeight >= pre.scrollHeight - 4;
    pre.textContent = this.logLines.join('\n');
    if (force || atBottom) pre.scrollTop = pre.scrollHeight;
  }

  async loadFiles() {
    this.lastFilesAt = Date.now();
    try {
      const files = await client.files(this.id);
      if (this.dead) return;
      this.files = files;
      const body = $('files-body');
      body.replaceChildren(...files.map((f) => h('tr', {},
        h('td', {}, h('a', { href: f.href || client.fileUrl(this.id, f.name), download: f.name.split('/').pop() }, f.name)),
        h('td', {}, fmt.formatBytes(f.size)),
        h('td', {}, f.step === null || f.step === undefined ? '—' : String(f.step)),
        h('td', { class: 'sha', title: f.sha256 || '' }, f.sha256 ? f.sha256.slice(0, 12) + '…' : '—'))));
      $('files-empty').hidden = files.length > 0;
      body.closest('table').hidden = files.length === 0;
      this.updateSnapshots();
    } catch (e) {
      if (!(e instanceof AuthError)) $('files-empty').hidden = false;
    }
  }

  // -- slice viewer

  setupSliceControls() {
    const spec = this.job.spec || {};
    const fields = sliceFields(spec);
    const fsel = $('slice-field');
    const prev = fsel.value;
    fsel.replaceChildren(...fields.map((f) => h('option', { value: f.value, dataset: { vector: f.components ? '1' : '' } }, f.label)));
    if (fields.some((f) => f.value === prev)) fsel.value = prev;
    $('slice-component').replaceChildren(...COMPONENTS.map((c) => h('option', { value: c.value }, c.label)));
    this.updateComponentState();
    this.updateIndexRange(true);
    this.updateSnapshots();
  }

  updateComponentState() {
    const opt = $('slice-field').selectedOptions[0];
    $('slice-component').disabled = !(opt && opt.dataset.vector);
  }

  updateIndexRange(middle = false) {
    const n = gridSize(this.job.spec);
    const a = AXES.indexOf($('slice-axis').value);
    const input = $('slice-index');
    input.max = String(n[a] - 1);
    if (middle || Number(input.value) > n[a] - 1) input.value = String(Math.floor(n[a] / 2));
    $('slice-index-out').value = input.value;
  }

  updateSnapshots() {
    // Snapshots: the job's list when the daemon gives one, else the steps the
    // spec implies (0, every, 2 every, ... and the last step) up to the
    // current step, plus any per-snapshot (vtk/) files.
    let steps = [];
    if (Array.isArray(this.job.snapshots)) steps = snapshotSteps(this.job, null);
    else {
      const spec = this.job.spec;
      const every = spec && spec.output ? Number(spec.output.every) || 0 : 0;
      const upto = this.job.state === 'completed' ? Number(spec && spec.steps) : Number(this.job.progress && this.job.progress.step);
      if (every > 0 && Number.isFinite(upto)) {
        for (let s = 0; s <= upto && steps.length < 500; s += every) steps.push(s);
        if (this.job.state === 'completed' && steps[steps.length - 1] !== upto) steps.push(upto);
      }
      steps = snapshotSteps({ snapshots: [...steps, ...snapshotSteps(null, this.files.filter((f) => /^vtk\//.test(f.name)))] }, null);
    }
    const sel = $('slice-step');
    const prev = sel.value;
    sel.replaceChildren(h('option', { value: '' }, 'latest'), ...steps.map((s) => h('option', { value: String(s) }, `step ${s}`)));
    if ([...sel.options].some((o) => o.value === prev)) sel.value = prev;
  }

  scheduleSlice() {
    clearTimeout(this.sliceTimer);
    this.sliceTimer = setTimeout(() => this.drawSlice(), 120);
  }

  async drawSlice(quiet = false, retry = 0) {
    if (this.dead) return;
    const fsel = $('slice-field');
    const field = fsel.value || 'phi';
    const vector = !!(fsel.selectedOptions[0] && fsel.selectedOptions[0].dataset.vector);
    const params = {
      field,
      component: vector ? $('slice-component').value : undefined,
      axis: $('slice-axis').value,
      index: $('slice-index').value,
      step: $('slice-step').value || undefined,
    };
    const meta = $('slice-meta');
    const seq = (this.sliceSeq = (this.sliceSeq || 0) + 1);
    meta.textContent = 'Loading slice…';
    try {
      const r = await client.slice(this.id, params);
      const slice = decodeSlice(await r.arrayBuffer(), (n) => r.headers.get(n));
      if (this.dead || seq !== this.sliceSeq) return;
      let circles = [];
      if ($('slice-particles').checked && this.job.spec && this.job.spec.particles) {
        try {
          const parts = await client.particles(this.id, slice.step ?? params.step);
          const spec = this.job.spec;
          circles = sliceCircles(parts.particles, { box: parts.box || boxSize(spec), n: gridSize(spec), axis: params.axis, index: Number(params.index) });
        } catch (e) { if (e instanceof AuthError) return; }
      }
      if (this.dead || seq !== this.sliceSeq) return;
      this.slice = slice;
      this.paintSlice(slice, circles);
      const label = fsel.selectedOptions[0] ? fsel.selectedOptions[0].textContent : field;
      meta.textContent = `${label}${vector ? ' [' + $('slice-component').selectedOptions[0].textContent + ']' : ''}, ` +
        `${params.axis} = ${params.index}, step ${slice.step ?? '?'}, t = ${fmt.formatValue(slice.time)}; ` +
        `${slice.rows}×${slice.cols}, min ${fmt.formatValue(slice.min)}, max ${fmt.formatValue(slice.max)}` +
        (circles.length ? `; ${circles.length} particle section${circles.length === 1 ? '' : 's'}` : '');
    } catch (e) {
      if (e instanceof AuthError || this.dead) return;
      if (e instanceof HttpError && e.status === 503 && retry < 3) {
        meta.textContent = 'The engine is writing the result file; retrying…';
        setTimeout(() => this.drawSlice(quiet, retry + 1), 1500);
        return;
      }
      meta.textContent = e instanceof HttpError && e.status === 404
        ? 'No snapshot for this choice yet.' : `Slice failed: ${errText(e)}`;
    }
  }

  paintSlice(slice, circles) {
    const { rows, cols } = slice;
    const canvas = $('slice-canvas');
    const scale = Math.max(1, Math.floor(Math.min(512 / cols, 512 / rows)));
    canvas.width = cols * scale;
    canvas.height = rows * scale;
    const off = document.createElement('canvas');
    off.width = cols; off.height = rows;
    const img = new ImageData(sliceToRGBA(slice.data, rows, cols, slice.min, slice.max), cols, rows);
    off.getContext('2d').putImageData(img, 0, 0);
    const ctx = canvas.getContext('2d');
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(off, 0, 0, canvas.width, canvas.height);
    // Particle sections: row 0 is at the bottom of the canvas.
    ctx.lineWidth = 2;
    for (const c of circles) {
      ctx.beginPath();
      ctx.ellipse(c.cx * scale, (rows - c.cy) * scale, c.r * scale, (c.ry ?? c.r) * scale, 0, 0, 2 * Math.PI);
      ctx.strokeStyle = 'rgba(0,0,0,0.75)'; ctx.lineWidth = 3.5; ctx.stroke();
      ctx.strokeStyle = '#ffffff'; ctx.lineWidth = 1.5; ctx.stroke();
    }
    // Colour bar.
    const cb = $('cbar');
    cb.width = 16; cb.height = 256;
    cb.getContext('2d').putImageData(new ImageData(colorbarRGBA(16, 256), 16, 256), 0, 0);
    $('cbar-max').textContent = fmt.formatValue(slice.max);
    $('cbar-min').textContent = fmt.formatValue(slice.min);
    canvas.dataset.drawn = String(Date.now());
  }

  hover(e) {
    const s = this.slice;
    if (!s) return;
    const canvas = $('slice-canvas');
    const x = (e.offsetX / canvas.clientWidth) * s.cols;
    const y = (e.offsetY / canvas.clientHeight) * s.rows;
    const v = valueAtPixel(s, x, y);
    $('slice-hover').textContent = v ? `row ${v.row}, col ${v.col}: ${fmt.formatValue(v.value)}` : '';
  }
}

// ---- routing -------------------------------------------------------------------

function showView(name) {
  for (const v of document.querySelectorAll('.view')) v.hidden = v.id !== `view-${name}`;
  for (const a of document.querySelectorAll('[data-nav]')) {
    if (a.dataset.nav === name) a.setAttribute('aria-current', 'page'); else a.removeAttribute('aria-current');
  }
}

async function route() {
  if (!app.authed) return;
  const hash = location.hash || '#/';
  const m = /^#\/job\/(.+)$/.exec(hash);
  if (app.page && !(m && decodeURIComponent(m[1]) === app.page.id)) { app.page.destroy(); app.page = null; }
  if (m) {
    const id = decodeURIComponent(m[1]);
    showView('job');
    document.title = `spflow — job ${id}`;
    if (!app.page) app.page = new JobPage(id);
  } else if (hash.startsWith('#/submit')) {
    showView('submit');
    document.title = 'spflow — submit';
    await showSubmit();
  } else {
    showView('queue');
    document.title = 'spflow — jobs';
    await loadQueue();
  }
}

// ---- start -----------------------------------------------------------------------

function wire() {
  const sel = $('state-filter');
  for (const s of fmt.STATES) sel.append(h('option', { value: s }, s));
  sel.addEventListener('change', () => { app.filter = sel.value; loadQueue(); });
  $('jobs-more').addEventListener('click', () => loadQueue(true));
  $('login-form').addEventListener('submit', onLoginSubmit);
  $('logout').addEventListener('click', logout);
  $('example').addEventListener('change', (e) => { if (e.target.value !== '') loadExample(Number(e.target.value)); });
  $('validate').addEventListener('click', () => validate());
  $('submit').addEventListener('click', () => submit());
  const ta = $('spec');
  ta.addEventListener('input', () => { setSubmitStatus(''); scheduleEditor(); });
  ta.addEventListener('scroll', syncScroll);
  ta.addEventListener('keydown', (e) => {
    // Tab indents inside the editor; Escape then Tab leaves it (keyboard users are not trapped).
    if (e.key === 'Escape') { ta.dataset.tabOut = '1'; return; }
    if (e.key === 'Tab' && !e.shiftKey && ta.dataset.tabOut !== '1') {
      e.preventDefault();
      ta.setRangeText('  ', ta.selectionStart, ta.selectionEnd, 'end');
      scheduleEditor();
    }
    if (e.key !== 'Escape' && e.key !== 'Tab') delete ta.dataset.tabOut;
  });
  window.addEventListener('hashchange', () => route());
}

async function boot() {
  wire();
  try {
    await client.listJobs({ limit: 1 });
    await onAuthed();
  } catch (e) {
    if (e instanceof AuthError) showLogin();
    else { showLogin(); flash(`The daemon did not answer: ${errText(e)}`); }
  }
}

// Exposed for the end-to-end test and for debugging from the console.
window.spflow = { app, hub, get live() { return live; } };
boot();
