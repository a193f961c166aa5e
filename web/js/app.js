// The spflowd web page: queue, submit and job views, the field-slice viewer.
// DOM code only; the logic it relies on lives in the sibling modules that
// node --test covers (sse, format, pointer, highlight, colormap, slice, plots).
//
// Routing is by hash: #/ (queue), #/submit, #/job/<id>.  One EventSource for
// the whole page (LiveConnection), opened after sign-in.

import { Client, AuthError, HttpError } from './api.js';
import { LiveConnection, EventHub, applyEvent, diffJobs } from './sse.js';
import * as fmt from './format.js';
import { placeErrors, parseWithPositions, JsonSyntaxError, offsetToLineCol } from './pointer.js';
import { SpecEditor } from './editor.js';
import {
  plotPanels, SeriesStore, xChoices, defaultX, observableGroups, defaultFrom, bandFor, overlay,
} from './plots.js';
import { PlotPanel } from './plotview.js';
import { sliceToRGBA, colorbarRGBA, mapFor, resampleBilinear } from './colormap.js';
import {
  decodeSlice, sliceCircles, sliceFields, COMPONENTS, gridSize, boxSize, snapshotSteps, AXES,
  axisTicks, planeAxes, planeAxisNames, cellToCoord, arrowField,
} from './slice.js';
import { labelOf, axisLabel, FIELD_UNITS, isSigned } from './units.js';
import { paramGroups, groupFiles, archiveNames } from './params.js';
import { packFrame, frameSpeeds, frameColours, syntheticFrame } from './particles3d.js';
import { parseCsv, msdPanel, vacfPanel, analysisNote } from './trajectory.js';
import { RESOURCE_KEYS, readResources, applyResources, resourcesText, whereText } from './resources.js';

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
  selected: new Set(),      // job ids ticked in the queue for the compare view
  pendingSpec: null,        // text for the submit form (clone and edit)
  compare: null,            // the open ComparePage, if any
  backends: null,           // GET /info backends, for the submit form
};

function updateCompareButton() {
  const n = app.selected.size;
  const b = $('compare-btn');
  b.disabled = n < 2;
  b.textContent = n ? `Compare selected (${n})` : 'Compare selected';
}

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
  app.selected.delete(id);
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
  updateCompareButton();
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
    const whereEl = h('span', { class: 'job-where' });
    const bar = h('div', { class: 'bar', role: 'progressbar', 'aria-valuemin': 0, 'aria-valuemax': 100 }, h('div', { class: 'fill' }));
    const text = h('div', { class: 'progress-text' });
    const mode = h('td');
    const created = h('td', { class: 'small' });
    const pick = h('input', { type: 'checkbox', class: 'pick', 'aria-label': `Compare ${jobName(job)}`, checked: app.selected.has(id),
      onchange: (e) => { if (e.target.checked) app.selected.add(id); else app.selected.delete(id); updateCompareButton(); } });
    const tr = h('tr', { dataset: { job: id } },
      h('td', { class: 'pick-cell' }, pick), h('td', { class: 'name' }, link, idEl), mode, h('td', {}, stateEl, whereEl), h('td', {}, bar, text), created);
    row = { tr, link, stateEl, whereEl, bar, text, mode, created };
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
  // a job handed to Slurm: its id and, while it waits there, why
  row.whereEl.textContent = whereText(job);
  setBar(row.bar, job);
  row.bar.setAttribute('aria-label', `Progress of ${jobName(job)}`);
  row.text.textContent = fmt.progressText(job.progress, job.state);
  row.created.textContent = fmt.formatTimestamp(job.created_at);
}

// ---- submit view -------------------------------------------------------------

async function showSubmit() {
  loadBackends();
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
    if (shown.length && !editor().value.trim() && app.pendingSpec === null) {
      sel.value = '0';
      loadExample(0);
    }
  }
  if (app.pendingSpec !== null) {
    setSpecText(app.pendingSpec);
    app.pendingSpec = null;
    $('example').value = '';
    setSubmitStatus('A copy of the job\'s spec: edit it, then Validate or Submit.', 'ok');
  }
  renderEditor();
}

function loadExample(k) {
  const ex = app.examples && app.examples[k];
  if (!ex) return;
  setSpecText(JSON.stringify(ex.spec, null, 2) + '\n');
}

/** Replace the editor's text (an example, a clone): old problems go. */
function setSpecText(text) {
  app.submitErrors = [];
  app.showSyntax = false;
  editor().value = text;
  setSubmitStatus('');
  renderEditor();
}

// ---- the submit form's resources: they edit the spec's "resources" object

/** The form shows what the spec in the editor says. */
function syncResourcesForm() {
  const v = readResources(editor().value);
  if (!v) return;
  for (const [k] of RESOURCE_KEYS) {
    const el = $(`res-${k}`);
    if (document.activeElement === el) continue;
    if (k === 'backend' && v[k] && ![...el.options].some((o) => o.value === v[k])) el.append(h('option', { value: v[k] }, v[k]));
    el.value = v[k];
  }
}

/** A form field changed: the spec's resources follow (the editor keeps the text that is submitted). */
function applyResourcesForm() {
  const values = {};
  for (const [k] of RESOURCE_KEYS) values[k] = $(`res-${k}`).value;
  const text = applyResources(editor().value, values);
  if (text === null) {
    setSubmitStatus('Fix the JSON first: the resources go into the spec.', 'bad');
    return;
  }
  editor().value = text;
  renderEditor();
}

/** The backends the daemon offers (GET /info), for the form's select. */
async function loadBackends() {
  if (app.backends) return;
  try {
    const info = await client.info();
    app.backends = Array.isArray(info && info.backends) ? info.backends : [];
  } catch (e) {
    app.backends = null; // asked again next time
    return;
  }
  const sel = $('res-backend');
  const cur = sel.value;
  const def = app.backends.find((b) => b.default);
  sel.replaceChildren(h('option', { value: '' }, def ? `(default: ${def.name})` : '(default)'),
    ...app.backends.map((b) => h('option', { value: b.name }, b.name)));
  sel.value = cur;
  syncResourcesForm();
}

function setSubmitStatus(text, kind = '') {
  const el = $('submit-status');
  el.textContent = text;
  el.className = 'status' + (kind ? ' ' + kind : '');
}

/** The CodeMirror editor, made on first use; the schema is fetched once for completion and hover. */
let specEditor = null;
function editor() {
  if (specEditor) return specEditor;
  specEditor = new SpecEditor($('editor'), { onChange: () => { setSubmitStatus(''); scheduleEditor(); } });
  client.schema().then((schema) => { if (schema) specEditor.setSchema(schema); }).catch(() => {});
  return specEditor;
}

/** The problems to show for the current text: local syntax error, else the daemon's errors placed by pointer. */
function currentProblems() {
  const text = editor().value;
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
  // Before the first Validate, say nothing; afterwards keep the problems on
  // their fields as the text changes (pointers are re-placed on every edit).
  const problems = app.submitErrors.length || app.showSyntax ? currentProblems() : { syntax: false, placed: [] };
  const placed = problems.placed;
  editor().setProblems(placed);
  const list = $('errors-list');
  list.replaceChildren(...placed.map((e, i) => h('li', { dataset: { pointer: e.pointer, line: e.line } },
    h('button', { type: 'button', onclick: () => editor().select(e.start, Math.max(e.start, e.end)) }, e.pointer || '(document)'),
    h('span', { class: 'where' }, `line ${e.line}, col ${e.col}${e.exact ? '' : ' (nearest present field)'}`),
    h('span', { class: 'detail', id: `err-${i}` }, e.detail))));
  $('errors-none').hidden = placed.length > 0;
  $('errors-none').textContent = 'Validate to check the spec against the daemon\'s schema.';
  syncResourcesForm();
}

/**
 * Validate with the daemon (dry run).  Returns true when the spec is valid.
 * On 422 the errors are kept by pointer and drawn at their fields.
 */
async function validate() {
  app.showSyntax = true;
  const text = editor().value;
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
    const job = await client.submit(editor().value, { idempotencyKey: key });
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

/**
 * The job's snapshot steps, with step 0: the engine writes the initial state
 * as a snapshot, and daemons before the one that lists it left it out.
 */
function withStepZero(job) {
  const steps = snapshotSteps(job, null);
  if (steps.length && steps[0] !== 0 && job.state !== 'queued') steps.unshift(0);
  return steps;
}

// ---- job view ----------------------------------------------------------------

class JobPage {
  constructor(id) {
    this.id = id;
    this.job = app.jobs.get(id) || { id };
    this.store = new SeriesStore();
    this.plots = [];          // [{panel, view: PlotPanel, u, el}]
    this.plotState = { x: null, log: false, fromUser: false, extra: [], removed: new Set() };
    this.summary = null;
    this.trajPlots = [];      // the MSD and VACF PlotPanels (msd.csv, vacf.csv)
    this.trajKey = null;      // which versions of the files they show
    this.view3d = null;       // ParticleView once the 3-D section is drawn
    this.p3d = { steps: [], cache: new Map(), index: 0, playing: false, timer: null, by: 'species' };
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
    for (const p of this.plots) p.view.destroy();
    this.plots = [];
    for (const p of this.trajPlots) p.destroy();
    this.trajPlots = [];
    clearTimeout(this.filesTimer);
    clearTimeout(this.p3d.timer);
    if (this.view3d) { this.view3d.destroy(); this.view3d = null; }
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
    $('slice-xlabel').textContent = '';
    $('slice-ylabel').textContent = '';
    $('params-body').replaceChildren();
    $('plot-from').value = '';
    $('plot-log').checked = false;
    $('plot-note').textContent = '';
    $('traj').hidden = true;
    $('traj-plots').replaceChildren();
    $('traj-note').textContent = '';
    $('files-note').textContent = '';
    $('p3d').replaceChildren(h('p', { class: 'muted' }, 'No particle frames yet.'));
    $('p3d-legend').replaceChildren();
    $('p3d-step').value = '';
    $('p3d-fps').textContent = '';
    $('p3d-play').textContent = 'Play';
    const dl = $('job-download-all');
    dl.removeAttribute('download');
    dl.setAttribute('href', '#');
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
    this.renderParams();
    this.setupSliceControls();
    await Promise.all([this.loadObservables(), this.loadLog(), this.loadFiles()]);
    if (this.dead) return;
    if (this.job.state !== 'queued' && (this.job.progress || this.job.state === 'completed')) {
      this.drawSlice(true);
      this.setup3d();
    }
  }

  renderParams() {
    // No particles, no 3-D view.
    const none = !(this.job.spec && this.job.spec.particles);
    $('p3d-title').hidden = none;
    document.querySelector('.p3d').hidden = none;
    const groups = paramGroups(this.job.spec);
    $('params-body').replaceChildren(...groups.map((g) => h('section', { class: 'param-group', dataset: { group: g.group } },
      h('h3', {}, g.group),
      h('dl', {}, ...g.rows.map((r) => h('div', { dataset: { key: r.key }, title: r.title || null },
        h('dt', {}, r.label), h('dd', {}, String(r.value), r.unit ? h('span', { class: 'unit' }, ' ' + r.unit) : null)))))));
  }

  /** Clone and edit: the submit form with this job's spec (without the engine's derived block). */
  cloneToSubmit() {
    const spec = structuredClone(this.job.spec || {});
    delete spec.derived;
    if (spec.name !== undefined) spec.name = `${spec.name || jobName(this.job)} (copy)`;
    app.pendingSpec = JSON.stringify(spec, null, 2) + '\n';
    location.hash = '#/submit';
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
      if (this.view3d) {
        const steps = withStepZero(job);
        if (steps.length > this.p3d.steps.length) { this.p3d.steps = steps; $('p3d-frame').max = String(steps.length - 1); }
      } else if (job.state !== 'queued') this.setup3d();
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
    for (const id of ['slice-arrows', 'slice-interp']) this.listen($(id), 'change', () => this.drawSlice());
    this.listen($('job-clone'), 'click', () => this.cloneToSubmit());
    this.listen($('plot-x'), 'change', () => { this.plotState.x = $('plot-x').value; this.plotState.xUser = true; this.ensurePanels(); });
    this.listen($('plot-log'), 'change', () => { this.plotState.log = $('plot-log').checked; this.ensurePanels(); });
    this.listen($('plot-from'), 'change', () => { this.plotState.fromUser = $('plot-from').value !== ''; this.ensurePanels(true); });
    this.listen($('plot-tools'), 'submit', (e) => e.preventDefault());
    this.listen($('plot-reset'), 'click', () => this.resetZoom());
    this.listen($('plot-pick'), 'change', () => {
      const n = $('plot-pick').value;
      if (n && !this.plotState.extra.includes(n)) this.plotState.extra.push(n);
      $('plot-pick').value = '';
      this.ensurePanels();
      const el = document.getElementById(`plot-obs-${n}`);
      if (el) el.scrollIntoView({ block: 'nearest' });
    });
    this.listen($('p3d-color'), 'change', () => { this.p3d.by = $('p3d-color').value; this.show3dFrame(this.p3d.index); });
    this.listen($('p3d-frame'), 'input', () => this.show3dFrame(Number($('p3d-frame').value)));
    this.listen($('p3d-play'), 'click', () => this.togglePlay());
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
      ['Runs on', resourcesText(j)],
    ];
    if (j.backend && j.backend !== 'local') {
      facts.push(['Scheduler id', j.scheduler_id ?? '—']);
      facts.push(['Scheduler state', j.scheduler_state || '—']);
      facts.push(['Reason', j.reason || '—']);
    }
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

  /** The panels to draw: the mode's presets plus the observables picked by hand. */
  panelList() {
    const names = [...this.store.names];
    const panels = plotPanels(jobMode(this.job), names).filter((p) => !this.plotState.removed.has(p.id));
    for (const n of this.plotState.extra) {
      if (this.store.names.has(n)) panels.push({ id: `obs-${n}`, title: labelOf(n), series: [n], custom: true });
    }
    return panels;
  }

  /** The step the plots start from: the user's, else the summary's averaging window. */
  fromStep() {
    const v = $('plot-from').value;
    if (this.plotState.fromUser && v !== '') return Number(v);
    const spec = this.job.spec || {};
    return defaultFrom(this.summary, spec.steps, this.store.lastStep);
  }

  /** x value of the first row at or after `step` (where a band starts). */
  xAtStep(step) {
    for (const s of this.store.steps()) {
      if (s >= step) { const v = this.store.rows.get(s)[this.plotState.x]; return v === undefined ? null : Number(v); }
    }
    return null;
  }

  bandsFor(panel) {
    if (!this.summary) return [];
    const out = [];
    panel.series.forEach((n, i) => {
      const b = bandFor(this.summary, n);
      if (b) out.push({ i, mean: b.mean, stderr: b.stderr, xFrom: this.xAtStep(b.from) });
    });
    return out;
  }

  updatePlotTools() {
    const names = [...this.store.names];
    const xsel = $('plot-x');
    const choices = xChoices(names);
    // The default follows the columns as they arrive (time, strain) until the user picks one.
    if (!this.plotState.xUser || !choices.includes(this.plotState.x)) this.plotState.x = defaultX(jobMode(this.job), names);
    const key = choices.join(',');
    if (xsel.dataset.key !== key) {
      xsel.replaceChildren(...choices.map((c) => h('option', { value: c }, axisLabel(c))));
      xsel.dataset.key = key;
    }
    xsel.value = this.plotState.x;
    const pick = $('plot-pick');
    const groups = observableGroups(names);
    const pkey = groups.map((g) => g.names.join(',')).join('|');
    if (pick.dataset.key !== pkey) {
      pick.replaceChildren(h('option', { value: '' }, '(observable…)'),
        ...groups.map((g) => h('optgroup', { label: g.group }, ...g.names.map((n) => h('option', { value: n }, `${n} — ${labelOf(n)}`)))));
      pick.dataset.key = pkey;
    }
    const from = this.fromStep();
    if (!this.plotState.fromUser) $('plot-from').value = from ? String(from) : '';
    $('plot-from').placeholder = '0';
    $('plot-note').textContent = from > 0
      ? `rows from step ${fmt.formatCount(from)}${this.summary && !this.plotState.fromUser ? ' (the summary\'s averaging window)' : ''}` +
        (this.summary ? '; dashed line and band: summary mean ± standard error' : '')
      : (this.summary ? 'dashed line and band: summary mean ± standard error' : '');
  }

  ensurePanels(force = false) {
    this.updatePlotTools();
    const panels = this.panelList();
    const st = this.plotState;
    const key = `${st.x}|${st.log}|${this.summary ? 1 : 0}|` + panels.map((p) => p.id + ':' + p.series.join(',')).join('|');
    if (key === this.panelKey && !force) return;
    this.panelKey = key;
    for (const p of this.plots) p.view.destroy();
    this.plots = [];
    const box = $('plots');
    box.replaceChildren();
    if (!panels.length) { box.append(h('p', { class: 'muted', id: 'plots-empty' }, 'No observables yet.')); return; }
    const from = this.fromStep();
    for (const panel of panels) {
      const el = h('div', { class: 'plot', id: `plot-${panel.id}`, dataset: { series: panel.series.join(',') } });
      const wrap = h('div', { class: 'plot-wrap' }, el);
      {
        wrap.append(h('button', { type: 'button', class: 'plot-close', title: 'Remove this plot', 'aria-label': `Remove the plot ${panel.title}`,
          onclick: () => {
            if (panel.custom) st.extra = st.extra.filter((n) => `obs-${n}` !== panel.id); else st.removed.add(panel.id);
            this.ensurePanels();
          } }, '×'));
      }
      box.append(wrap);
      const data = this.store.data(st.x, panel.series, from);
      const view = new PlotPanel(el, data, { id: panel.id, title: panel.title, series: panel.series, x: st.x, log: st.log, bands: this.bandsFor(panel) });
      this.plots.push({ panel, view, el, u: view.u });
    }
  }

  schedulePlot() {
    if (this.frame) return;
    this.frame = requestAnimationFrame(() => {
      this.frame = 0;
      const from = this.fromStep();
      for (const p of this.plots) p.view.setData(this.store.data(this.plotState.x, p.panel.series, from));
    });
  }

  resetZoom() {
    const from = this.fromStep();
    for (const p of this.plots) p.view.resetZoom(this.store.data(this.plotState.x, p.panel.series, from));
  }

  resizePlots() {
    for (const p of this.plots) p.view.resize();
    for (const p of this.trajPlots) p.resize();
    if (this.view3d) this.view3d.resize();
  }

  /** summary.json, once the manifest lists it (the run's averages, for the bands and "from"). */
  async loadSummary() {
    if (this.summary || this.dead) return;
    if (this.files.some((f) => f.name === 'summary.json')) {
      try {
        const r = await fetch(client.fileUrl(this.id, 'summary.json'), { credentials: 'same-origin', cache: 'no-store' });
        if (r.ok) {
          const s = await r.json();
          if (this.dead) return;
          this.summary = s;
          this.ensurePanels(true);
          return;
        }
      } catch { /* retried below */ }
    }
    // A finished run has (or is about to list) its summary: a failed or early look is
    // retried a few times, so one lost request does not leave the plots without bands.
    this.summaryTries = (this.summaryTries || 0) + 1;
    if (fmt.isTerminal(this.job.state) && this.summaryTries <= 10) setTimeout(() => { if (!this.dead) this.loadFiles(); }, 1000);
  }

  // -- trajectories

  /**
   * msd.csv, vacf.csv and analysis.json once the manifest lists them (spflow run
   * writes them when a run with particle frames completes): the MSD on log-log
   * axes with the fitted line over its window, the normalised VACF.
   */
  async loadTrajectory() {
    const spec = this.job.spec || {};
    $('traj').hidden = !spec.particles;
    if (!spec.particles || this.dead) return;
    const fm = this.files.find((f) => f.name === 'msd.csv'), fv = this.files.find((f) => f.name === 'vacf.csv');
    // A finished run lists its analysis with its last files: a look before that (or a
    // failed fetch below) is retried a few times, as loadSummary does.
    const retry = () => {
      this.trajTries = (this.trajTries || 0) + 1;
      if (fmt.isTerminal(this.job.state) && this.trajTries <= 10) setTimeout(() => { if (!this.dead) this.loadFiles(); }, 1000);
    };
    if (!fm || !fv) {
      if (!this.trajKey) retry();
      if (!this.trajKey) {
        $('traj-note').textContent = fmt.isTerminal(this.job.state)
          ? 'No trajectory analysis: it needs two particle frames or more (output.particles_every).'
          : 'The MSD and VACF appear when the run completes: spflow run writes msd.csv and vacf.csv from the particle frames (output.particles_every).';
      }
      return;
    }
    const fa = this.files.find((f) => f.name === 'analysis.json');
    const key = [fm, fv, fa].map((f) => (f ? f.sha256 || f.size : '')).join(':');
    if (key === this.trajKey || this.trajLoading) return;
    this.trajLoading = true;
    const get = async (name) => {
      const r = await fetch(client.fileUrl(this.id, name), { credentials: 'same-origin', cache: 'no-store' });
      if (!r.ok) throw new Error(`${name}: HTTP ${r.status}`);
      return r.text();
    };
    try {
      const [mt, vt, at] = await Promise.all([get('msd.csv'), get('vacf.csv'), fa ? get('analysis.json') : null]);
      if (this.dead) return;
      this.drawTrajectory(parseCsv(mt), parseCsv(vt), at ? JSON.parse(at) : null);
      this.trajKey = key;
    } catch (e) {
      if (!(e instanceof AuthError)) $('traj-note').textContent = `Trajectory analysis not available: ${errText(e)}`;
      retry();
    } finally {
      this.trajLoading = false;
    }
  }

  drawTrajectory(msd, vacf, analysis) {
    for (const p of this.trajPlots) p.destroy();
    this.trajPlots = [];
    const box = $('traj-plots');
    box.replaceChildren();
    const m = msdPanel(msd, analysis), v = vacfPanel(vacf);
    const add = (id, title, panel, opts) => {
      const el = h('div', { class: 'plot', id: `plot-traj-${id}`, dataset: { series: panel.series.join(',') } });
      box.append(h('div', { class: 'plot-wrap' }, el));
      this.trajPlots.push(new PlotPanel(el, panel.data, { id, title, series: panel.series, labels: panel.labels, x: 'lag_time', ...opts }));
    };
    if (m.data[0].length) add('msd', 'Mean-square displacement (log–log)', m, { log: true, logx: true });
    if (v.data[0].length > 1) add('vacf', 'Velocity autocorrelation, normalised', v, {});
    $('traj-note').textContent = analysisNote(analysis) + (m.data[0].length ? '' : ' The particles did not move: no MSD to plot on log axes.');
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
      if (this.hasArchive === undefined && files.length) this.hasArchive = await client.hasArchive(this.id);
      if (this.dead) return;
      this.renderFiles();
      this.updateSnapshots();
      this.loadSummary();
      this.loadTrajectory();
    } catch (e) {
      if (!(e instanceof AuthError)) $('files-empty').hidden = false;
    }
  }

  /** The manifest in groups; numbered series (one file per snapshot) collapsed to one row. */
  renderFiles() {
    const files = this.files;
    const groups = groupFiles(files);
    this.fileGroups = groups;
    const body = $('files-body');
    const rows = [];
    const fileRow = (f, g) => h('tr', { class: 'file', dataset: { group: g.id }, hidden: g.series && !this.openGroups?.has(g.id) },
      h('td', {}, h('a', { href: f.href || client.fileUrl(this.id, f.name), download: f.name.split('/').pop() }, f.name)),
      h('td', {}, fmt.formatBytes(f.size)),
      h('td', {}, f.step === null || f.step === undefined ? '—' : String(f.step)),
      h('td', { class: 'sha', title: f.sha256 || '' }, f.sha256 ? f.sha256.slice(0, 12) + '…' : '—'));
    this.openGroups ||= new Set();
    for (const g of groups) {
      const n = g.files.length;
      const steps = g.files.map((f) => f.step).filter((v) => v !== null && v !== undefined);
      const toggle = g.series
        ? h('button', { type: 'button', class: 'link-btn', 'aria-expanded': String(this.openGroups.has(g.id)), onclick: (e) => {
          const open = !this.openGroups.has(g.id);
          if (open) this.openGroups.add(g.id); else this.openGroups.delete(g.id);
          e.currentTarget.setAttribute('aria-expanded', String(open));
          e.currentTarget.textContent = `${open ? '▾' : '▸'} ${g.title}`;
          for (const tr of body.querySelectorAll(`tr.file[data-group="${CSS.escape(g.id)}"]`)) tr.hidden = !open;
        } }, `${this.openGroups.has(g.id) ? '▾' : '▸'} ${g.title}`)
        : h('span', { class: 'group-title' }, g.title);
      rows.push(h('tr', { class: 'group', dataset: { group: g.id } },
        h('td', {}, toggle, h('span', { class: 'muted small' }, ` ${n} file${n === 1 ? '' : 's'}`)),
        h('td', {}, fmt.formatBytes(g.size)),
        h('td', {}, steps.length > 1 ? `${steps[0]}–${steps[steps.length - 1]}` : steps.length ? String(steps[0]) : '—'),
        h('td', {}, this.downloadControl(g.files.map((f) => f.name), `Download ${g.title}`, 'download'))));
      for (const f of g.files) rows.push(fileRow(f, g));
    }
    body.replaceChildren(...rows);
    $('files-empty').hidden = files.length > 0;
    body.closest('table').hidden = files.length === 0;
    const all = $('job-download-all');
    all.onclick = null;
    if (!files.length) { all.setAttribute('href', '#'); all.setAttribute('aria-disabled', 'true'); return; }
    all.removeAttribute('aria-disabled');
    if (this.hasArchive) {
      all.setAttribute('href', client.archiveUrl(this.id));
      all.setAttribute('download', `${jobName(this.job).replace(/[^\w.-]+/g, '_') || this.id}.tar`);
      $('files-note').textContent = 'Download all: one tar archive of every file.';
    } else {
      all.setAttribute('href', '#');
      all.onclick = (e) => { e.preventDefault(); this.downloadEach(archiveNames(groups)); };
      $('files-note').textContent = 'This daemon has no archive endpoint: "Download all" and the group buttons download the files one by one.';
    }
  }

  /** A group's download: one archive link when the daemon has the endpoint, else a button that fetches each file. */
  downloadControl(names, title, text) {
    if (this.hasArchive) {
      return h('a', { class: 'button small', href: client.archiveUrl(this.id, names), download: '', title }, text);
    }
    return h('button', { type: 'button', class: 'small', title, onclick: () => this.downloadEach(names) }, text);
  }

  /** Download several files without an archive: one hidden link click per file, spaced out. */
  downloadEach(names) {
    names.forEach((name, k) => setTimeout(() => {
      const a = h('a', { href: client.fileUrl(this.id, name), download: name.split('/').pop(), hidden: true });
      document.body.append(a);
      a.click();
      a.remove();
    }, k * 250));
    flash(`Downloading ${names.length} file${names.length === 1 ? '' : 's'}…`, 'info');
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
    if (Array.isArray(this.job.snapshots)) steps = withStepZero(this.job);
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
      const spec = this.job.spec || {};
      let circles = [];
      if ($('slice-particles').checked && spec.particles) {
        try {
          const parts = await client.particles(this.id, slice.step ?? params.step);
          circles = sliceCircles(parts.particles, { box: parts.box || boxSize(spec), n: gridSize(spec), axis: params.axis, index: Number(params.index) });
        } catch (e) { if (e instanceof AuthError) return; }
      }
      // In-plane velocity: the two components along the slice's column and row axes.
      let arrows = null;
      if ($('slice-arrows').checked && (spec.output?.fields || ['velocity']).includes('velocity')) {
        try {
          const pa = planeAxes(params.axis);
          const comp = async (c) => {
            const rr = await client.slice(this.id, { ...params, field: 'u', component: String(c), step: slice.step ?? params.step });
            return decodeSlice(await rr.arrayBuffer(), (n) => rr.headers.get(n));
          };
          const [uc, ur] = await Promise.all([comp(pa.col), comp(pa.row)]);
          arrows = arrowField(uc.data, ur.data, slice.rows, slice.cols, Math.max(1, Math.round(Math.max(slice.rows, slice.cols) / 20)));
        } catch (e) { if (e instanceof AuthError) return; }
      }
      if (this.dead || seq !== this.sliceSeq) return;
      this.slice = slice;
      this.sliceAxis = params.axis;
      this.paintSlice(slice, circles, arrows, field, params.component);
      const label = fsel.selectedOptions[0] ? fsel.selectedOptions[0].textContent : field;
      const unit = FIELD_UNITS[field] && FIELD_UNITS[field] !== '1' ? ` [${FIELD_UNITS[field]}]` : '';
      const dx = boxSize(spec)[AXES.indexOf(params.axis)] / gridSize(spec)[AXES.indexOf(params.axis)];
      meta.textContent = `${label}${vector ? ' [' + $('slice-component').selectedOptions[0].textContent + ']' : ''}${unit}, ` +
        `${params.axis} = ${fmt.formatValue(Number(params.index) * dx)} dx (index ${params.index}), step ${slice.step ?? '?'}, t = ${fmt.formatValue(slice.time)} τ; ` +
        `${slice.rows}×${slice.cols}, min ${fmt.formatValue(slice.min)}, max ${fmt.formatValue(slice.max)}` +
        (circles.length ? `; ${circles.length} particle section${circles.length === 1 ? '' : 's'}` : '') +
        (arrows ? `; arrows: in-plane velocity, longest ${fmt.formatValue(arrows.vmax)} dx/τ` : '');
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

  /**
   * Draw the slice with its coordinate axes (node i at x = i dx, row 0 at the
   * bottom), the particle sections and the optional velocity arrows.
   */
  paintSlice(slice, circles, arrows, field, component) {
    const { rows, cols } = slice;
    const spec = this.job.spec || {};
    const pa = planeAxes(this.sliceAxis);
    const names = planeAxisNames(this.sliceAxis);
    const n = gridSize(spec), L = boxSize(spec);
    const dxc = L[pa.col] / n[pa.col], dxr = L[pa.row] / n[pa.row];
    const scale = Math.max(1, Math.floor(Math.min(480 / cols, 480 / rows)));
    const M = { l: 48, r: 10, t: 8, b: 30 };
    const W = cols * scale, H = rows * scale;
    const canvas = $('slice-canvas');
    canvas.width = W + M.l + M.r;
    canvas.height = H + M.t + M.b;
    this.sliceGeom = { M, scale, rows, cols, dxc, dxr, names };
    const ctx = canvas.getContext('2d');
    ctx.fillStyle = '#ffffff';
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    const map = mapFor(isSigned(field, component), slice.min, slice.max);
    const bilinear = $('slice-interp').value === 'bilinear';
    if (bilinear && scale > 1) {
      const big = resampleBilinear(slice.data, rows, cols, scale);
      ctx.putImageData(new ImageData(sliceToRGBA(big, H, W, map.lo, map.hi, { lut: map.lut }), W, H), M.l, M.t);
    } else {
      const off = document.createElement('canvas');
      off.width = cols; off.height = rows;
      off.getContext('2d').putImageData(new ImageData(sliceToRGBA(slice.data, rows, cols, map.lo, map.hi, { lut: map.lut }), cols, rows), 0, 0);
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(off, M.l, M.t, W, H);
    }
    canvas.dataset.cmap = map.name;
    canvas.dataset.interp = bilinear ? 'bilinear' : 'nearest';
    // Axes: ticks at node coordinates.
    ctx.strokeStyle = '#5a6272';
    ctx.fillStyle = '#1d2330';
    ctx.lineWidth = 1;
    ctx.strokeRect(M.l - 0.5, M.t - 0.5, W + 1, H + 1);
    ctx.font = '11px system-ui, "DejaVu Sans", sans-serif';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'top';
    for (const t of axisTicks(cols, dxc)) {
      const x = M.l + t.cell * scale;
      ctx.beginPath(); ctx.moveTo(x, M.t + H); ctx.lineTo(x, M.t + H + 5); ctx.stroke();
      ctx.fillText(fmt.formatTick(t.value), x, M.t + H + 7);
    }
    ctx.textAlign = 'right';
    ctx.textBaseline = 'middle';
    for (const t of axisTicks(rows, dxr)) {
      const y = M.t + (rows - t.cell) * scale;
      ctx.beginPath(); ctx.moveTo(M.l - 5, y); ctx.lineTo(M.l, y); ctx.stroke();
      ctx.fillText(fmt.formatTick(t.value), M.l - 7, y);
    }
    $('slice-xlabel').textContent = `${names.col} [dx]`;
    $('slice-ylabel').textContent = `${names.row} [dx]`;
    ctx.save();
    ctx.beginPath();
    ctx.rect(M.l, M.t, W, H);
    ctx.clip();
    // Particle sections: row 0 is at the bottom of the canvas.
    for (const c of circles) {
      ctx.beginPath();
      ctx.ellipse(M.l + c.cx * scale, M.t + (rows - c.cy) * scale, c.r * scale, (c.ry ?? c.r) * scale, 0, 0, 2 * Math.PI);
      ctx.strokeStyle = 'rgba(0,0,0,0.75)'; ctx.lineWidth = 3.5; ctx.stroke();
      ctx.strokeStyle = '#ffffff'; ctx.lineWidth = 1.5; ctx.stroke();
    }
    if (arrows && arrows.vmax > 0) {
      const stride = Math.max(1, Math.round(Math.max(rows, cols) / 20));
      const k = (0.9 * stride * scale) / arrows.vmax;
      for (const a of arrows.arrows) {
        const x0 = M.l + a.cx * scale, y0 = M.t + (rows - a.cy) * scale;
        const x1 = x0 + a.vx * k, y1 = y0 - a.vy * k;
        const len = Math.hypot(x1 - x0, y1 - y0);
        if (len < 1) continue;
        const ux = (x1 - x0) / len, uy = (y1 - y0) / len, head = Math.min(6, 0.4 * len);
        const path = () => {
          ctx.beginPath();
          ctx.moveTo(x0, y0); ctx.lineTo(x1, y1);
          ctx.moveTo(x1, y1); ctx.lineTo(x1 - head * (ux - 0.5 * uy), y1 - head * (uy + 0.5 * ux));
          ctx.moveTo(x1, y1); ctx.lineTo(x1 - head * (ux + 0.5 * uy), y1 - head * (uy - 0.5 * ux));
        };
        path(); ctx.strokeStyle = 'rgba(255,255,255,0.85)'; ctx.lineWidth = 3; ctx.stroke();
        path(); ctx.strokeStyle = '#111111'; ctx.lineWidth = 1.2; ctx.stroke();
      }
      canvas.dataset.arrows = String(arrows.arrows.length);
    } else delete canvas.dataset.arrows;
    ctx.restore();
    // Colour bar.
    const cb = $('cbar');
    cb.width = 16; cb.height = 256;
    cb.getContext('2d').putImageData(new ImageData(colorbarRGBA(16, 256, map.lut), 16, 256), 0, 0);
    $('cbar-max').textContent = fmt.formatValue(map.hi);
    $('cbar-min').textContent = fmt.formatValue(map.lo);
    canvas.dataset.drawn = String(Date.now());
  }

  hover(e) {
    const s = this.slice, g = this.sliceGeom;
    if (!s || !g) return;
    const canvas = $('slice-canvas');
    const px = (e.offsetX * canvas.width) / canvas.clientWidth - g.M.l;
    const py = (e.offsetY * canvas.height) / canvas.clientHeight - g.M.t;
    const c = Math.floor(px / g.scale), rTop = Math.floor(py / g.scale);
    if (c < 0 || c >= s.cols || rTop < 0 || rTop >= s.rows) { $('slice-hover').textContent = ''; return; }
    const r = s.rows - 1 - rTop;
    const v = s.data[r * s.cols + c];
    $('slice-hover').textContent = `${g.names.col} = ${fmt.formatValue(cellToCoord(c + 0.5, g.dxc))}, ` +
      `${g.names.row} = ${fmt.formatValue(cellToCoord(r + 0.5, g.dxr))} dx: ${fmt.formatValue(v)}`;
  }

  // -- 3-D particles

  /** Particle frames: their own steps (output.particles_every), from the daemon; else the snapshot steps. */
  async setup3d() {
    const spec = this.job.spec || {};
    if (!spec.particles || this.view3d || this.setting3d) return;
    this.setting3d = true;
    try {
      const steps = withStepZero(this.job);
      const first = await client.particles(this.id, undefined, true).catch((e) => {
        if (!(e instanceof AuthError)) $('p3d').replaceChildren(h('p', { class: 'muted' }, `No particle frames: ${errText(e)}`));
        return null;
      });
      if (!first || this.dead) return;
      const { ParticleView } = await import('./view3d.js');
      if (this.dead) return;
      try {
        this.view3d = new ParticleView($('p3d'));
      } catch (e) {
        $('p3d').replaceChildren(h('p', { class: 'error' }, `The 3-D view needs WebGL: ${e.message}`));
        return;
      }
      this.p3d.steps = first.steps && first.steps.length ? first.steps : steps.length ? steps : [first.step];
      this.p3d.cache.set(first.step, packFrame(first));
      this.p3d.box = first.box || boxSize(spec);
      this.view3d.setBox(this.p3d.box);
      const slider = $('p3d-frame');
      slider.max = String(this.p3d.steps.length - 1);
      const k = Math.max(0, this.p3d.steps.indexOf(first.step));
      slider.value = String(k);
      await this.show3dFrame(k);
    } finally {
      this.setting3d = false;
    }
  }

  async frame3d(k) {
    const step = this.p3d.steps[k];
    if (step === undefined) return null;
    if (!this.p3d.cache.has(step)) {
      const f = await client.particles(this.id, step);
      this.p3d.cache.set(step, packFrame(f));
    }
    return this.p3d.cache.get(step);
  }

  async show3dFrame(k) {
    if (!this.view3d) return;
    const seq = (this.p3dSeq = (this.p3dSeq || 0) + 1);
    let f, prev = null;
    try {
      f = await this.frame3d(k);
      if (this.p3d.by === 'speed' && k > 0) prev = await this.frame3d(k - 1);
    } catch (e) {
      if (!(e instanceof AuthError)) $('p3d-meta').textContent = `Frame failed: ${errText(e)}`;
      return;
    }
    if (this.dead || !f || seq !== this.p3dSeq || !this.view3d) return;
    this.p3d.index = k;
    const speeds = this.p3d.by === 'speed' ? frameSpeeds(f, prev, this.p3d.box) : null;
    const col = frameColours(f, this.p3d.by, speeds);
    this.view3d.setFrame(f, col.colors);
    $('p3d-frame').value = String(k);
    $('p3d-step').value = `step ${f.step}, t = ${fmt.formatValue(f.time)} τ (${k + 1}/${this.p3d.steps.length})`;
    const legend = col.range
      ? [h('span', {}, `speed (displacement since the previous frame / Δt): 0 … ${fmt.formatValue(col.range[1])} dx/τ, viridis`)]
      : col.legend.map((l) => h('span', { class: 'swatch-item' }, h('span', { class: 'swatch', dataset: { c: l.css } }), l.label));
    $('p3d-legend').replaceChildren(...legend);
    for (const sw of $('p3d-legend').querySelectorAll('.swatch')) sw.style.background = sw.dataset.c;
    $('p3d-meta').textContent = `${f.n} particle${f.n === 1 ? '' : 's'}, box ${this.p3d.box.map((v) => fmt.formatValue(v)).join(' × ')} dx. ` +
      'Drag to rotate, scroll to zoom, right-drag to pan.';
    $('p3d').dataset.instances = String(this.view3d.instances);
  }

  togglePlay() {
    this.p3d.playing = !this.p3d.playing;
    $('p3d-play').textContent = this.p3d.playing ? 'Pause' : 'Play';
    clearTimeout(this.p3d.timer);
    if (!this.p3d.playing) return;
    const tick = async () => {
      if (!this.p3d.playing || this.dead) return;
      const next = (this.p3d.index + 1) % Math.max(1, this.p3d.steps.length);
      await this.show3dFrame(next);
      this.p3d.timer = setTimeout(tick, 250);
    };
    tick();
  }

  /** For the frame-rate measurement: show n synthetic particles (two species) in this job's box. */
  async syntheticParticles(n) {
    if (!this.view3d) {
      const { ParticleView } = await import('./view3d.js');
      this.view3d = new ParticleView($('p3d'));
    }
    // A lattice with spacing 2.4 a: dense as a concentrated suspension, no overlaps.
    const a = 4, m = Math.ceil(Math.cbrt(n));
    const box = [m * 2.4 * a, m * 2.4 * a, m * 2.4 * a];
    const f = packFrame(syntheticFrame(n, box, a));
    this.p3d.box = box;
    this.view3d.setBox(box);
    const col = frameColours(f, 'species', null);
    this.view3d.setFrame(f, col.colors);
    this.p3dSeq = (this.p3dSeq || 0) + 1;      // a frame still loading must not replace these
    $('p3d').dataset.instances = String(this.view3d.instances);
    $('p3d-step').value = 'synthetic frame';
    $('p3d-meta').textContent = `${n} synthetic particles (a = ${a}, lattice spacing 2.4 a) in a box ${box.map((v) => fmt.formatValue(v)).join(' × ')} dx: the frame-rate test.`;
    $('p3d-legend').replaceChildren(...col.legend.map((l) => h('span', { class: 'swatch-item' }, h('span', { class: 'swatch', dataset: { c: l.css } }), l.label)));
    for (const sw of $('p3d-legend').querySelectorAll('.swatch')) sw.style.background = sw.dataset.c;
    return this.view3d.instances;
  }
}

// ---- compare runs -----------------------------------------------------------------

/** Prefer the observable that a mode is about; else the first one all runs share. */
const COMPARE_FIRST = ['eta_eff', 'mobility_x', 'mobility', 'vp_y', 'vp_x', 'kinetic_energy'];

class ComparePage {
  constructor(ids) {
    this.ids = ids;
    this.runs = [];           // [{id, job, store, summary, label}]
    this.view = null;
    this.dead = false;
    this.zoomData = null;
    this.listeners = [];
    const on = (el, t, f) => { el.addEventListener(t, f); this.listeners.push([el, t, f]); };
    for (const id of ['cmp-obs', 'cmp-x', 'cmp-log', 'cmp-from']) on($(id), 'change', () => this.draw());
    on($('cmp-tools'), 'submit', (e) => e.preventDefault());
    on($('cmp-reset'), 'click', () => { if (this.view) this.view.resetZoom(this.zoomData); });
    this.onResize = () => this.view && this.view.resize();
    window.addEventListener('resize', this.onResize);
    $('cmp-plot').replaceChildren(h('p', { class: 'muted' }, 'Loading…'));
    $('cmp-jobs').replaceChildren();
    $('cmp-note').textContent = '';
    this.load();
  }

  destroy() {
    this.dead = true;
    for (const [el, t, f] of this.listeners) el.removeEventListener(t, f);
    window.removeEventListener('resize', this.onResize);
    if (this.view) this.view.destroy();
  }

  async load() {
    const runs = await Promise.all(this.ids.map(async (id) => {
      try {
        const [job, obs, files] = await Promise.all([client.job(id), client.observables(id), client.files(id).catch(() => [])]);
        const store = new SeriesStore();
        store.load(obs);
        let summary = null;
        if (files.some((f) => f.name === 'summary.json')) {
          const r = await fetch(client.fileUrl(id, 'summary.json'), { credentials: 'same-origin', cache: 'no-store' }).catch(() => null);
          if (r && r.ok) summary = await r.json().catch(() => null);
        }
        return { id, job, store, summary };
      } catch (e) {
        if (!(e instanceof AuthError)) flash(`Could not load job ${id}: ${errText(e)}`);
        return null;
      }
    }));
    if (this.dead) return;
    this.runs = runs.filter(Boolean);
    const names = this.runs.map((r) => jobName(r.job));
    this.runs.forEach((r, k) => { r.label = names.indexOf(names[k]) !== names.lastIndexOf(names[k]) ? `${names[k]} (${fmt.shortId(r.id)})` : names[k]; });
    $('cmp-jobs').replaceChildren(...this.runs.map((r) => h('li', {},
      h('a', { href: `#/job/${encodeURIComponent(r.id)}` }, r.label), ' ',
      h('span', { class: 'muted small' }, `${jobMode(r.job)}, ${r.job.state}, ${fmt.formatCount(r.store.rows.size)} rows`))));
    if (!this.runs.length) { $('cmp-plot').replaceChildren(h('p', { class: 'muted' }, 'No runs to compare: tick jobs in the queue.')); return; }
    // Observables and x columns every run has.
    const common = (f) => this.runs.map((r) => new Set(f(r))).reduce((a, b) => new Set([...a].filter((x) => b.has(x))));
    const obs = common((r) => [...r.store.names]);
    const groups = observableGroups([...obs]);
    const osel = $('cmp-obs');
    osel.replaceChildren(...groups.map((g) => h('optgroup', { label: g.group }, ...g.names.map((n) => h('option', { value: n }, `${n} — ${labelOf(n)}`)))));
    const first = COMPARE_FIRST.find((n) => obs.has(n)) || (groups[0] && groups[0].names[0]);
    if (first) osel.value = first;
    const xs = xChoices([...obs]);
    $('cmp-x').replaceChildren(...xs.map((c) => h('option', { value: c }, axisLabel(c))));
    const modes = new Set(this.runs.map((r) => jobMode(r.job)));
    $('cmp-x').value = defaultX(modes.size === 1 ? [...modes][0] : '', [...obs]);
    // From: the latest of the runs' summary windows (every run past its transient).
    const froms = this.runs.map((r) => defaultFrom(r.summary, r.job.spec && r.job.spec.steps, r.store.lastStep));
    $('cmp-from').value = String(Math.max(0, ...froms) || '');
    this.draw();
  }

  draw() {
    if (this.dead || !this.runs.length) return;
    const obs = $('cmp-obs').value, x = $('cmp-x').value;
    if (!obs) return;
    const from = $('cmp-from').value === '' ? null : Number($('cmp-from').value);
    const runs = this.runs.map((r) => {
      const d = r.store.data(x, [obs], from);
      return { label: r.label, x: d[0], y: d[1] };
    });
    const { data, labels } = overlay(runs);
    this.zoomData = data;
    const bands = [];
    this.runs.forEach((r, i) => {
      const b = bandFor(r.summary, obs);
      if (!b) return;
      let xFrom = null;
      for (const s of r.store.steps()) if (s >= b.from) { xFrom = Number(r.store.rows.get(s)[x]); break; }
      const xs = runs[i].x;
      bands.push({ i, mean: b.mean, stderr: b.stderr, xFrom, xTo: xs.length ? xs[xs.length - 1] : null });
    });
    if (this.view) this.view.destroy();
    const el = $('cmp-plot');
    this.view = new PlotPanel(el, data, {
      id: 'compare', title: `${labelOf(obs)}: ${labels.length} runs`, series: labels.map(() => obs), labels, x,
      log: $('cmp-log').checked, bands, ylabel: axisLabel(obs), height: 360,
    });
    el.dataset.series = labels.join('|');
    $('cmp-note').textContent = `Drag across the plot to zoom, double-click or Reset to undo.` +
      (bands.length ? ' Dashed lines and bands: each run\'s summary mean ± standard error.' : '');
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
  if (app.compare && !hash.startsWith('#/compare')) { app.compare.destroy(); app.compare = null; }
  if (hash.startsWith('#/compare')) {
    const ids = decodeURIComponent((/[?&]ids=([^&]*)/.exec(hash) || [])[1] || '').split(',').filter(Boolean);
    showView('compare');
    document.title = 'spflow — compare runs';
    if (app.compare) app.compare.destroy();
    app.compare = new ComparePage(ids);
  } else if (m) {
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
  $('compare-btn').addEventListener('click', () => {
    location.hash = `#/compare?ids=${encodeURIComponent([...app.selected].join(','))}`;
  });
  $('login-form').addEventListener('submit', onLoginSubmit);
  $('logout').addEventListener('click', logout);
  $('example').addEventListener('change', (e) => { if (e.target.value !== '') loadExample(Number(e.target.value)); });
  for (const [k] of RESOURCE_KEYS) $(`res-${k}`).addEventListener('change', applyResourcesForm);
  $('validate').addEventListener('click', () => validate());
  $('submit').addEventListener('click', () => submit());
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
window.spflow = { app, hub, get live() { return live; }, get editor() { return editor(); } };
boot();
