// End-to-end test of the web page in headless Chromium (Debian `chromium`),
// driven by playwright-core (from web/package-lock.json; never a downloaded
// browser).  It starts the daemon on a random loopback port with a fresh data
// dir, signs in with the token, submits an example, watches the progress bar,
// checks the plots and the slice viewer draw real pixels, cancels a second
// job, and tries an invalid spec (error at its field, nothing submitted).
//
//   SPFLOWD=/path/to/spflowd node web/e2e/e2e.mjs
// Environment:
//   SPFLOWD                the daemon binary (required unless SPFLOW_E2E_SERVER=mock)
//   SPFLOWD_ARGS           extra daemon arguments, space separated
//   SPFLOW_E2E_SERVER=mock use web/e2e/mock_server.mjs instead (development only)
//   SPFLOW_E2E_ARTIFACTS   where screenshots go (default ./artifacts/web)
//   SPFLOW_EXAMPLES_DIR    the repository's examples/ (default ../../examples); the test
//                          serves copies of them plus one tiny example of its own
//                          ("e2e-tiny", a 16^3 sediment run), so that it stays fast
//   SPFLOW_E2E_EXAMPLE     example name to submit (default e2e-tiny)
//   SPFLOW_E2E_STEPS       steps for the watched job (default 300)
//   CHROMIUM               browser binary (default /usr/bin/chromium)
//   SPFLOW_E2E_KEEP=1      keep the temp data dir

import test from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdtempSync, mkdirSync, readFileSync, writeFileSync, existsSync, rmSync, readdirSync, copyFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const HERE = dirname(fileURLToPath(import.meta.url));
const WEB = resolve(HERE, '..');
const ART = resolve(process.env.SPFLOW_E2E_ARTIFACTS || join(process.cwd(), 'artifacts', 'web'));
const CHROME = process.env.CHROMIUM || '/usr/bin/chromium';
const MOCK = process.env.SPFLOW_E2E_SERVER === 'mock';
const STEPS = Number(process.env.SPFLOW_E2E_STEPS || 300);
const EXAMPLE = process.env.SPFLOW_E2E_EXAMPLE || 'e2e-tiny';
const STEPS_FOR_FROM = () => Math.floor(STEPS * 0.6);

/** A small, quick run: two heavy particles settling in a 16^3 box. */
const TINY = {
  schema: 'spflow/job/1', name: 'e2e tiny sediment', mode: 'navier_stokes', mesh: { n: [16, 16, 16] },
  fluid: { fix_cell: [false, true, false] },
  particles: { radius: 3, xi: 1, species: [{ count: 2, mass_ratio: 2 }] }, gravity: { g: 0.05 },
  steps: 300, output: { every: 100 },
};

/** The examples the daemon serves in the test: the repository's, plus e2e-tiny. */
function examplesDir(data) {
  const dir = join(data, '..', `${data.split('/').pop()}-examples`);
  mkdirSync(dir, { recursive: true });
  const repo = resolve(process.env.SPFLOW_EXAMPLES_DIR || join(WEB, '..', 'examples'));
  if (existsSync(repo)) {
    for (const name of readdirSync(repo)) {
      const spec = join(repo, name, 'spec.json');
      if (existsSync(spec)) { mkdirSync(join(dir, name), { recursive: true }); copyFileSync(spec, join(dir, name, 'spec.json')); }
    }
  }
  mkdirSync(join(dir, 'e2e-tiny'), { recursive: true });
  writeFileSync(join(dir, 'e2e-tiny', 'spec.json'), JSON.stringify(TINY, null, 2) + '\n');
  return dir;
}
mkdirSync(ART, { recursive: true });

/** The second-round views need the real engine's files (summary.json, VTK series, frames). */
const needsEngine = (t) => { if (MOCK) { t.skip('needs the real daemon and engine'); return true; } return false; };

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

async function waitFor(what, fn, { timeout = 30000, every = 100 } = {}) {
  const t0 = Date.now();
  let last;
  while (Date.now() - t0 < timeout) {
    try { last = await fn(); if (last) return last; } catch (e) { last = e; }
    await sleep(every);
  }
  throw new Error(`timed out after ${timeout} ms waiting for ${what}${last instanceof Error ? `: ${last.message}` : ''}`);
}

// ---- the daemon ------------------------------------------------------------------

async function startDaemon() {
  const data = mkdtempSync(join(tmpdir(), 'spflow-e2e-'));
  let cmd, args;
  if (MOCK) {
    cmd = process.execPath;
    args = [join(HERE, 'mock_server.mjs'), '--listen', '127.0.0.1:0', '--data', data];
  } else {
    cmd = process.env.SPFLOWD;
    if (!cmd || !existsSync(cmd)) throw new Error(`SPFLOWD must name the spflowd binary (got ${cmd || 'nothing'})`);
    const extra = (process.env.SPFLOWD_ARGS || '').split(/\s+/).filter(Boolean);
    // Our examples dir replaces any --examples given (it holds copies of those too).
    const k = extra.indexOf('--examples');
    if (k >= 0) { process.env.SPFLOW_EXAMPLES_DIR ||= extra[k + 1]; extra.splice(k, 2); }
    args = ['--listen', '127.0.0.1:0', '--data', data, '--examples', examplesDir(data), ...extra];
  }
  const child = spawn(cmd, args, { stdio: ['ignore', 'pipe', 'pipe'], detached: false });
  let out = '', err = '';
  child.stdout.on('data', (d) => { out += d; });
  child.stderr.on('data', (d) => { err += d; });
  let exited = null;
  child.on('exit', (code, sig) => { exited = { code, sig }; });
  const port = await waitFor('the daemon to report its port', () => {
    if (exited) throw new Error(`daemon exited (${JSON.stringify(exited)}): ${err.slice(-2000)}`);
    const first = out.split('\n')[0];
    const m = out.includes('\n') && /(?:127\.0\.0\.1|localhost|\]):(\d+)/.exec(first);
    if (m) return Number(m[1]);
    const pf = join(data, 'port');
    if (existsSync(pf)) { const p = Number(readFileSync(pf, 'utf8').trim()); if (p > 0) return p; }
    return 0;
  }, { timeout: 20000 });
  const token = await waitFor('DATA/token', () => existsSync(join(data, 'token')) && readFileSync(join(data, 'token'), 'utf8').trim());
  const stop = async () => {
    if (!exited) {
      child.kill('SIGTERM');
      await waitFor('the daemon to exit', () => exited, { timeout: 15000 }).catch(() => child.kill('SIGKILL'));
    }
    if (process.env.SPFLOW_E2E_KEEP !== '1') {
      rmSync(data, { recursive: true, force: true });
      rmSync(join(data, '..', `${data.split('/').pop()}-examples`), { recursive: true, force: true });
    }
  };
  return { base: `http://127.0.0.1:${port}`, token, data, stop, logs: () => ({ out, err }) };
}

// ---- page helpers -------------------------------------------------------------------

/** Count of pixels near an RGB colour in a canvas (in the page). */
async function colourPixels(page, selector, rgb, tol = 40) {
  return page.evaluate(([sel, c, t]) => {
    const cv = document.querySelector(sel);
    if (!cv || !cv.width || !cv.height) return -1;
    const d = cv.getContext('2d').getImageData(0, 0, cv.width, cv.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i + 3] > 0 && Math.abs(d[i] - c[0]) <= t && Math.abs(d[i + 1] - c[1]) <= t && Math.abs(d[i + 2] - c[2]) <= t) n++;
    }
    return n;
  }, [selector, rgb, tol]);
}

/** Distinct opaque colours in a canvas (quantised), and the opaque pixel count. */
async function canvasStats(page, selector) {
  return page.evaluate((sel) => {
    const cv = document.querySelector(sel);
    if (!cv || !cv.width || !cv.height) return { colours: 0, opaque: 0 };
    const d = cv.getContext('2d').getImageData(0, 0, cv.width, cv.height).data;
    const set = new Set();
    let opaque = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i + 3] === 0) continue;
      opaque++;
      set.add(((d[i] >> 3) << 10) | ((d[i + 1] >> 3) << 5) | (d[i + 2] >> 3));
    }
    return { colours: set.size, opaque };
  }, selector);
}

/** Jobs the daemon holds, through the page's own session cookie. */
async function jobCount(page) {
  return page.evaluate(async () => {
    let n = 0, cursor = null;
    do {
      const r = await fetch('/api/v1/jobs?limit=200' + (cursor ? `&cursor=${encodeURIComponent(cursor)}` : ''));
      if (!r.ok) throw new Error(`list: ${r.status}`);
      const b = await r.json();
      n += b.items.length;
      cursor = b.next_cursor;
    } while (cursor);
    return n;
  });
}

async function shot(page, name, locator) {
  const file = join(ART, name);
  if (locator) await locator.screenshot({ path: file });
  else await page.screenshot({ path: file, fullPage: true });
  return file;
}

/** Choose the cheapest example (grid points x steps), or the named one. */
function pickExample(examples) {
  const k = examples.findIndex((e) => e.name === EXAMPLE);
  if (k >= 0) return k;
  assert.ok(MOCK || !process.env.SPFLOW_E2E_EXAMPLE, `example ${EXAMPLE} not offered (have ${examples.map((e) => e.name).join(', ')})`);
  const cost = (e) => {
    const n = (e.spec.mesh && e.spec.mesh.n) || [64, 64, 64];
    const parts = e.spec.particles ? e.spec.particles.species.reduce((a, s) => a + (s.count || 0), 0) : 0;
    return n[0] * n[1] * n[2] * (e.spec.mode === 'electrolyte' ? 3 : 1) * (parts > 0 ? 1 : 10);
  };
  let best = 0;
  examples.forEach((e, k) => { if (cost(e) < cost(examples[best])) best = k; });
  return best;
}

/** Put a spec into the editor as the user would see it (pretty JSON). */
async function setSpec(page, spec) {
  await page.evaluate((text) => { window.spflow.editor.value = text; }, JSON.stringify(spec, null, 2) + '\n');
}

/** The editor's text. */
const specText = (page) => page.evaluate(() => window.spflow.editor.value);

/** Drag across a uPlot panel's plotting area, from fraction a to b of its width. */
async function dragPlot(page, selector, a, b) {
  await page.locator(`${selector} .u-over`).scrollIntoViewIfNeeded();
  const box = await page.locator(`${selector} .u-over`).boundingBox();
  const y = box.y + box.height / 2;
  await page.mouse.move(box.x + a * box.width, y);
  await page.mouse.down();
  await page.mouse.move(box.x + ((a + b) / 2) * box.width, y, { steps: 4 });
  await page.mouse.move(box.x + b * box.width, y, { steps: 4 });
  await page.mouse.up();
}

/** Pixels of a canvas differing from its corner colour (a drawn WebGL scene is not blank). */
async function nonBackgroundPixels(page, selector) {
  return page.evaluate((sel) => {
    const src = document.querySelector(sel);
    if (!src) return -1;
    const c = document.createElement('canvas');
    c.width = src.width; c.height = src.height;
    const ctx = c.getContext('2d');
    ctx.drawImage(src, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - d[0]) + Math.abs(d[i + 1] - d[1]) + Math.abs(d[i + 2] - d[2]) > 30) n++;
    return n;
  }, selector);
}

/** POST a spec through the page's session and wait until the job is terminal. */
async function runJob(page, spec, timeout = 180000) {
  const job = await page.evaluate(async (sp) => {
    const r = await fetch('/api/v1/jobs', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(sp) });
    return { status: r.status, body: await r.json() };
  }, spec);
  assert.equal(job.status, 201, JSON.stringify(job.body));
  return waitFor(`job ${spec.name} to finish`, async () => {
    const j = await page.evaluate(async (id) => (await fetch(`/api/v1/jobs/${id}`)).json(), job.body.id);
    if (j.state === 'failed') throw new Error(`${spec.name} failed: ${j.error}`);
    return j.state === 'completed' ? j : null;
  }, { timeout, every: 300 });
}

// ---- the test --------------------------------------------------------------------------

test('web page end to end against the daemon', { timeout: 540000 }, async (t) => {
  const d = await startDaemon();
  const userData = mkdtempSync(join(tmpdir(), 'spflow-chromium-'));
  const ctx = await chromium.launchPersistentContext(userData, {
    executablePath: CHROME,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1280, height: 900 },
  });
  const pageErrors = [];
  try {
    const page = ctx.pages()[0] || await ctx.newPage();
    page.on('pageerror', (e) => pageErrors.push(String(e)));
    page.on('console', (m) => {
      if (m.type() !== 'error') return;
      console.log('[page console]', m.text());
      if (/Content Security Policy|Refused to/i.test(m.text())) pageErrors.push(m.text());
    });
    // Count EventSource constructions: the page must open exactly one.
    await page.addInitScript(() => {
      const Orig = window.EventSource;
      window.__esCount = 0;
      window.EventSource = class extends Orig { constructor(...a) { super(...a); window.__esCount++; } };
    });

    let examples, exIndex, exampleSpec;

    await t.test('sign in with the token', async () => {
      await page.goto(d.base + '/');
      await page.locator('#view-login').waitFor({ state: 'visible', timeout: 15000 });
      await shot(page, '01-login.png');
      // A wrong token is refused and the form stays.
      await page.fill('#token', 'not-the-token');
      await page.click('#login-form button[type=submit]');
      await page.locator('#login-error').waitFor({ state: 'visible' });
      await page.fill('#token', d.token);
      await page.click('#login-form button[type=submit]');
      await page.locator('#view-queue').waitFor({ state: 'visible', timeout: 15000 });
      const stored = await page.evaluate(() => JSON.stringify(localStorage) + JSON.stringify(sessionStorage) + location.href + document.cookie);
      assert.ok(!stored.includes(d.token), 'the token must not be kept in storage, the URL or a script-readable cookie');
      assert.equal(await page.inputValue('#token'), '', 'token field is cleared');
    });

    let jobA, watchedRows = STEPS;
    const shearJobs = [];
    await t.test('submit an example and watch its progress bar advance', async () => {
      await page.click('a[data-nav=submit]');
      await page.locator('#view-submit').waitFor({ state: 'visible' });
      examples = await page.evaluate(async () => (await fetch('/api/v1/examples')).json());
      assert.ok(Array.isArray(examples) && examples.length > 0, 'the daemon offers examples');
      exIndex = pickExample(examples);
      await page.selectOption('#example', String(exIndex));
      // Every examples/<name>/spec.json of the repository is offered.
      const repo = resolve(process.env.SPFLOW_EXAMPLES_DIR || join(WEB, '..', 'examples'));
      if (!MOCK && existsSync(repo)) {
        const offered = await page.locator('#example option').allTextContents();
        for (const name of readdirSync(repo)) {
          if (existsSync(join(repo, name, 'spec.json'))) assert.ok(offered.includes(name), `example ${name} is offered`);
        }
      }
      const text = await specText(page);
      exampleSpec = JSON.parse(text);
      assert.equal(exampleSpec.mode, examples[exIndex].spec.mode, 'the example is in the editor');
      // Keep the run short, with a few snapshots and several progress reports.
      const spec = structuredClone(exampleSpec);
      spec.name = 'e2e watched';
      spec.steps = STEPS;
      spec.output = { ...(spec.output || {}), every: Math.max(1, Math.floor(STEPS / 4)), formats: ['hdf5', 'vtk'] };
      // dense particle frames for the MSD and VACF (output.particles_every)
      if (spec.particles) spec.output.particles_every = Math.max(1, Math.floor(STEPS / 30));
      delete spec.output.checkpoint_every;
      watchedRows = Math.floor(STEPS / (spec.output.observables_every || 1));
      await setSpec(page, spec);
      // The resources form edits the spec's "resources" (issue 11): one thread per rank.
      await waitFor('the backends of the daemon in the form', async () =>
        (await page.locator('#res-backend option').allTextContents()).includes('local'), { timeout: 10000 });
      await page.fill('#res-threads', '1');
      await page.dispatchEvent('#res-threads', 'change');
      const withRes = JSON.parse(await specText(page));
      assert.deepEqual(withRes.resources, { threads: 1 }, 'the form wrote resources into the spec');
      await shot(page, '02a-submit-resources.png', page.locator('#view-submit'));
      await page.click('#validate');
      await page.locator('#submit-status.ok').waitFor({ timeout: 20000 });
      const before = await jobCount(page);
      // Record every value the bar takes, from the page itself.
      await page.click('#submit');
      await page.waitForURL(/#\/job\//, { timeout: 20000 });
      jobA = decodeURIComponent(page.url().split('#/job/')[1]);
      assert.equal(await jobCount(page), before + 1, 'exactly one job was created');
      await page.evaluate(() => {
        window.__bar = [];
        const bar = document.getElementById('job-bar');
        const rec = () => window.__bar.push(Number(bar.getAttribute('aria-valuenow') || 0));
        rec();
        new MutationObserver(rec).observe(bar, { attributes: true, attributeFilter: ['aria-valuenow'] });
      });
      await waitFor('a progress value strictly between 0 and 100', async () => {
        const v = await page.evaluate(() => window.__bar);
        return v.some((x) => x > 0 && x < 100) || (await page.textContent('#job-state')) === 'completed';
      }, { timeout: 120000, every: 50 });
      await shot(page, '02-job-running.png');
      const facts = await page.textContent('#job-facts');
      assert.ok(/Runs on\s*local · 1 rank × 1 thread/.test(facts), `the job page says where it runs: ${facts}`);
      await waitFor('the job to complete', async () => {
        const st = await page.textContent('#job-state');
        if (st === 'failed') throw new Error(`job failed: ${await page.textContent('#job-error')}`);
        return st === 'completed';
      }, { timeout: 300000, every: 250 });
      const values = await page.evaluate(() => window.__bar);
      const distinct = [...new Set(values)];
      assert.ok(distinct.length >= 3, `the bar moved through several values (saw ${distinct.join(', ')})`);
      for (let k = 1; k < values.length; k++) assert.ok(values[k] >= values[k - 1], `the bar never goes back (${values.join(', ')})`);
      assert.equal(values[values.length - 1], 100, 'the bar ends full');
    });

    await t.test('plots are drawn with data', async () => {
      await page.locator('#plot-kinetic_energy canvas').waitFor({ timeout: 20000 });
      // The first series stroke is #0072b2.
      // Every observables row is plotted, not only the samples in progress events.
      const rows = await waitFor('all rows in the plot', async () => {
        const k = await page.evaluate(() => window.spflow.app.page.store.rows.size);
        return k >= watchedRows ? k : 0;
      }, { timeout: 15000 }).catch(async () => page.evaluate(() => window.spflow.app.page.store.rows.size));
      assert.ok(rows >= watchedRows, `the plot holds every observables row (${rows}, want ${watchedRows}+)`);
      const n = await waitFor('kinetic-energy line pixels', async () => {
        const c = await colourPixels(page, '#plot-kinetic_energy canvas', [0, 114, 178], 50);
        return c > 30 ? c : 0;
      }, { timeout: 20000 });
      assert.ok(n > 30, `plot has line pixels (${n})`);
      const vp = await colourPixels(page, '#plot-vp canvas', [0, 114, 178], 50);
      assert.ok(vp > 0, 'particle velocity plot has data');
      const mode = exampleSpec.mode;
      if (mode === 'shear') await page.locator('#plot-eta_eff canvas').waitFor();
      if (mode === 'electrolyte') await page.locator('#plot-mobility canvas').waitFor();
      await shot(page, '03-job-completed.png');
      await shot(page, '04-plots.png', page.locator('#plots'));
    });

    await t.test('log tail and files are listed', async () => {
      await waitFor('log text', async () => ((await page.textContent('#job-log')) || '').trim().length > 0, { timeout: 15000 });
      await waitFor('files', async () => (await page.locator('#files-body tr').count()) > 0, { timeout: 15000 });
      const href = await page.locator('#files-body a[href*="/files/"]').first().getAttribute('href');
      assert.match(href, /\/api\/v1\/jobs\/[^/]+\/files\//);
      const status = await page.evaluate(async (u) => (await fetch(u, { method: 'HEAD' })).status, href);
      assert.equal(status, 200, 'a listed file downloads');
    });

    await t.test('trajectory: the MSD on log-log axes and the VACF from the particle frames', async (t2) => {
      if (needsEngine(t2)) return;
      if (!exampleSpec.particles) { t2.skip('the example has no particles'); return; }
      await page.locator('#traj').scrollIntoViewIfNeeded();
      await page.locator('#plot-traj-msd canvas').waitFor({ timeout: 30000 });
      await page.locator('#plot-traj-vacf canvas').waitFor({ timeout: 10000 });
      const frames = Math.floor(STEPS / Math.max(1, Math.floor(STEPS / 30))) + 1;
      const u = await page.evaluate(() => {
        const [m, v] = window.spflow.app.page.trajPlots;
        return { xd: m.u.scales.x.distr, yd: m.u.scales.y.distr, n: m.u.data[0].length, series: m.opts.series, vn: v.u.data[0].length };
      });
      assert.equal(u.xd, 3, 'the MSD has a log x axis');
      assert.equal(u.yd, 3, 'and a log y axis');
      assert.equal(u.n, frames - 1, 'every lag but 0 is plotted');
      assert.equal(u.vn, frames, 'the VACF from lag 0');
      assert.deepEqual(u.series.slice(0, 4), ['msd', 'msd_x', 'msd_y', 'msd_z']);
      const px = await colourPixels(page, '#plot-traj-msd canvas', [0, 114, 178], 50);
      assert.ok(px > 30, `the MSD line is drawn (${px} pixels)`);
      const vx = await colourPixels(page, '#plot-traj-vacf canvas', [0, 114, 178], 50);
      assert.ok(vx > 30, `the VACF line is drawn (${vx} pixels)`);
      const note = await page.textContent('#traj-note');
      assert.ok(note.includes(`${frames} of ${frames} particle frames`), note);
      // the analysis files: their own group in the file list, served as CSV and JSON
      await page.locator('#files-body tr.group[data-group="analysis"]').waitFor({ timeout: 10000 });
      const types = await page.evaluate(async (id) => Promise.all(['msd.csv', 'vacf.csv', 'analysis.json'].map(async (n) =>
        (await fetch(`/api/v1/jobs/${encodeURIComponent(id)}/files/${n}`)).headers.get('content-type'))), jobA);
      assert.match(types[0], /^text\/csv/);
      assert.match(types[1], /^text\/csv/);
      assert.match(types[2], /^application\/json/);
      await shot(page, '04b-trajectory.png', page.locator('#traj'));
    });

    await t.test('slice viewer draws a field with a colour bar', async () => {
      await page.locator('#slice-canvas').scrollIntoViewIfNeeded();
      const drawnBefore = await page.getAttribute('#slice-canvas', 'data-drawn');
      await page.selectOption('#slice-field', 'phi');
      await page.click('#slice-draw');
      await waitFor('the slice to be drawn', async () => {
        const v = await page.getAttribute('#slice-canvas', 'data-drawn');
        const meta = await page.textContent('#slice-meta');
        if (/failed|No snapshot/.test(meta)) throw new Error(meta);
        return v && v !== drawnBefore;
      }, { timeout: 30000 });
      const s = await canvasStats(page, '#slice-canvas');
      assert.ok(s.opaque > 0 && s.colours >= 3, `slice canvas shows a field (${JSON.stringify(s)})`);
      const cb = await canvasStats(page, '#cbar');
      assert.ok(cb.colours >= 20, `colour bar is a gradient (${JSON.stringify(cb)})`);
      assert.notEqual((await page.textContent('#cbar-max')).trim(), '', 'max label');
      assert.notEqual((await page.textContent('#cbar-min')).trim(), '', 'min label');
      await shot(page, '05-slice.png', page.locator('.slice'));
      // The value under the cursor is read out.
      const box = await page.locator('#slice-canvas').boundingBox();
      await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
      await waitFor('the hover readout in physical coordinates', async () => /^x = [\d.]+, y = [\d.]+ dx: /.test(await page.textContent('#slice-hover')), { timeout: 5000 });
      // Coordinates on both axes; a sequential map for phi.
      assert.equal(await page.textContent('#slice-xlabel'), 'x [dx]');
      assert.equal(await page.textContent('#slice-ylabel'), 'y [dx]');
      assert.equal(await page.getAttribute('#slice-canvas', 'data-cmap'), 'viridis');
      // An earlier snapshot can be chosen.
      const steps = await page.locator('#slice-step option').evaluateAll((os) => os.map((o) => o.value).filter((v) => v !== ''));
      assert.ok(steps.length >= 2, `several snapshots are offered (${steps.join(', ')})`);
      await page.selectOption('#slice-step', steps[0]);
      await waitFor(`the slice at step ${steps[0]}`, async () => new RegExp(`step ${steps[0]},`).test(await page.textContent('#slice-meta')), { timeout: 30000 });
      await page.selectOption('#slice-step', '');
      // Velocity magnitude along another axis also draws.
      await page.selectOption('#slice-field', 'u');
      await page.selectOption('#slice-axis', 'y');
      await waitFor('the velocity slice', async () => /u \(velocity\)/.test(await page.textContent('#slice-meta')), { timeout: 30000 });
      const s2 = await canvasStats(page, '#slice-canvas');
      assert.ok(s2.opaque > 0, 'velocity slice drawn');
    });

    await t.test('slice viewer: diverging map for a signed component, velocity arrows, bilinear display, step 0', async (t2) => {
      if (needsEngine(t2)) return;
      await page.selectOption('#slice-axis', 'z');
      await page.selectOption('#slice-field', 'u');
      await page.selectOption('#slice-component', '0');
      await waitFor('the u_x slice', async () => (await page.getAttribute('#slice-canvas', 'data-cmap')) === 'coolwarm' &&
        /\[x\]/.test(await page.textContent('#slice-meta')), { timeout: 30000 });
      const lo = Number((await page.textContent('#cbar-min')).replace('−', '-'));
      const hi = Number((await page.textContent('#cbar-max')).replace('−', '-'));
      assert.ok(Math.abs(lo + hi) <= 1e-9 * Math.max(1, Math.abs(hi)) || lo === -hi, `the diverging range is centred on 0 (${lo} … ${hi})`);
      await page.check('#slice-arrows');
      await waitFor('velocity arrows', async () => Number(await page.getAttribute('#slice-canvas', 'data-arrows')) > 0, { timeout: 30000 });
      await page.selectOption('#slice-interp', 'bilinear');
      await waitFor('bilinear display', async () => (await page.getAttribute('#slice-canvas', 'data-interp')) === 'bilinear', { timeout: 30000 });
      await shot(page, '05b-slice-ux-arrows-bilinear.png', page.locator('.slice'));
      // Step 0 (the initial state) is offered and draws.
      assert.ok(await page.locator('#slice-step option[value="0"]').count() === 1, 'step 0 is offered');
      await page.uncheck('#slice-arrows');
      await page.selectOption('#slice-field', 'phi');
      await page.selectOption('#slice-step', '0');
      await waitFor('the slice at step 0', async () => {
        const m = await page.textContent('#slice-meta');
        if (/No snapshot|failed/.test(m)) throw new Error(m);
        return /step 0,/.test(m);
      }, { timeout: 30000 });
      assert.equal(await page.getAttribute('#slice-canvas', 'data-cmap'), 'viridis', 'phi is a sequential map');
      await shot(page, '05c-slice-step0.png', page.locator('.slice'));
      await page.selectOption('#slice-step', '');
      await page.selectOption('#slice-interp', 'nearest');
    });

    await t.test('job page: parameters with units, grouped files, download all', async (t2) => {
      if (needsEngine(t2)) return;
      const dd = (key) => page.textContent(`#params-body [data-key="${key}"] dd`);
      assert.match(await dd('radius'), new RegExp(`^${exampleSpec.particles.radius} dx$`));
      assert.match(await dd('dt'), /^[\d.e-]+ τ$/);
      assert.match(await dd('phi'), /^0\.\d+/);
      assert.match(await dd('n'), new RegExp(exampleSpec.mesh.n.join(' × ')));
      await shot(page, '03b-parameters.png', page.locator('#params'));
      // Per-snapshot VTK files are one collapsed row per series.
      const series = page.locator('#files-body tr.group[data-group^="series:"]');
      assert.ok(await series.count() >= 1, 'a collapsed snapshot series');
      const gid = await series.first().getAttribute('data-group');
      const members = page.locator(`#files-body tr.file[data-group="${gid}"]`);
      assert.ok(await members.count() >= 2, 'the series holds several files');
      assert.equal(await members.first().isHidden(), true, 'collapsed by default');
      await series.first().locator('button.link-btn').click();
      assert.equal(await members.first().isVisible(), true, 'expanded on click');
      await shot(page, '13-files.png', page.locator('.files'));
      await series.first().locator('button.link-btn').click();
      // Download all: the archive when the daemon has it, else each file.
      const href = await page.getAttribute('#job-download-all', 'href');
      if (/\/archive/.test(href)) {
        const st = await page.evaluate(async (u) => (await fetch(u, { method: 'HEAD' })).status, href);
        assert.equal(st, 200, 'the archive downloads');
      } else {
        const dl = page.waitForEvent('download', { timeout: 15000 });
        await page.click('#job-download-all');
        assert.ok((await dl).suggestedFilename(), 'a file download starts');
      }
    });

    await t.test('plots: units, drag-to-zoom and reset, log scale, picker, from step, summary band', async (t2) => {
      if (needsEngine(t2)) return;
      const sel = '#plot-kinetic_energy';
      // uPlot draws the axis labels on its canvas: read them from the plot's options.
      const labels = await page.evaluate(() => window.spflow.app.page.plots[0].view.u.axes.map((a) => a.label));
      assert.deepEqual(labels, ['time t [τ]', 'kinetic energy [ρ dx⁵/τ²]'], 'axis labels with units');
      const xr = () => page.evaluate(() => { const u = window.spflow.app.page.plots[0].view.u; return [u.scales.x.min, u.scales.x.max]; });
      const full = await xr();
      await dragPlot(page, sel, 0.3, 0.6);
      const zoomed = await xr();
      assert.ok(zoomed[0] > full[0] && zoomed[1] < full[1], `drag zooms in (${full} -> ${zoomed})`);
      await shot(page, '04b-plot-zoomed.png', page.locator(sel));
      await page.click('#plot-reset');
      assert.deepEqual(await xr(), full, 'reset restores the full range');
      // Log scale: log10 for a positive series, asinh when a series has values <= 0.
      await page.check('#plot-log');
      const distr = await page.getAttribute(sel, 'data-distr');
      assert.ok(distr === '3' || distr === '4', `log y (${distr})`);
      assert.equal(await page.evaluate(() => window.spflow.app.page.plots[0].view.u.scales.y.distr), Number(distr));
      await shot(page, '04c-plot-log.png', page.locator(sel));
      await page.uncheck('#plot-log');
      // Any observable from the picker.
      await page.selectOption('#plot-pick', 'max_divergence');
      await page.locator('#plot-obs-max_divergence canvas').waitFor({ timeout: 10000 });
      // From: the rows before it leave the plot; by default the summary's window.
      // summary.json is fetched after the manifest lists it, asynchronously: wait for it.
      const readFrom = () => page.evaluate(() => window.spflow.app.page.summary && window.spflow.app.page.summary.average_from_step);
      await waitFor('summary.json loaded', async () => Number.isFinite(await readFrom()), { timeout: 15000 });
      const summaryFrom = await readFrom();
      assert.equal(await page.inputValue('#plot-from'), String(summaryFrom), 'from defaults to the averaging window');
      assert.match(await page.textContent('#plot-note'), /summary mean ± standard error/);
      const bands = await page.evaluate(() => window.spflow.app.page.plots[0].view.bands.length);
      assert.ok(bands >= 1, 'the summary band is drawn');
      const n0 = await page.evaluate(() => window.spflow.app.page.plots[0].view.u.data[0].length);
      await page.fill('#plot-from', String(Math.floor(STEPS_FOR_FROM())));
      await page.dispatchEvent('#plot-from', 'change');
      await waitFor('fewer rows after from', async () => (await page.evaluate(() => window.spflow.app.page.plots[0].view.u.data[0].length)) < n0, { timeout: 10000 });
      await page.fill('#plot-from', '');
      await page.dispatchEvent('#plot-from', 'change');
      await shot(page, '04-plots.png', page.locator('#plots'));
    });

    await t.test('3-D particle view: one sphere per particle, time slider, play/pause, frame rate with 3204 particles', async (t2) => {
      if (needsEngine(t2)) return;
      await page.locator('#p3d canvas').waitFor({ timeout: 30000 });
      await page.locator('#p3d-title').scrollIntoViewIfNeeded();
      const count = exampleSpec.particles.species.reduce((a, sp) => a + sp.count, 0);
      await waitFor('the instances', async () => Number(await page.getAttribute('#p3d', 'data-instances')) === count, { timeout: 20000 });
      assert.ok(await nonBackgroundPixels(page, '#p3d canvas') > 500, 'the spheres and the box are drawn');
      const frames = Number(await page.getAttribute('#p3d-frame', 'max')) + 1;
      assert.ok(frames >= 2, `several particle frames (${frames})`);
      await page.fill('#p3d-frame', '0');
      await page.dispatchEvent('#p3d-frame', 'input');
      await waitFor('frame 0', async () => /^step 0,/.test(await page.textContent('#p3d-step')), { timeout: 10000 });
      await page.click('#p3d-play');
      assert.equal(await page.textContent('#p3d-play'), 'Pause');
      await waitFor('playback to advance', async () => !/^step 0,/.test(await page.textContent('#p3d-step')), { timeout: 10000 });
      await page.click('#p3d-play');
      assert.equal(await page.textContent('#p3d-play'), 'Play');
      await page.selectOption('#p3d-color', 'speed');
      await waitFor('speed colouring', async () => /speed/.test(await page.textContent('#p3d-legend')), { timeout: 10000 });
      await shot(page, '14-particles-3d.png', page.locator('.p3d'));
      await page.selectOption('#p3d-color', 'species');
      // 3204 particles (the issue's size): one sphere each; the frame rate is measured and reported, not asserted.
      const n = await page.evaluate(() => window.spflow.app.page.syntheticParticles(3204));
      assert.equal(n, 3204, 'one instance per particle');
      const fps = await page.evaluate(() => window.spflow.app.page.view3d.measureFps(4000));
      // What a user dragging the view gets: half resolution while it moves.
      const moving = await page.evaluate(() => window.spflow.app.page.view3d.measureFps(4000, { interactive: true }));
      console.log(`# 3-D view, 3204 particles, camera moving (half resolution): ${moving.fps.toFixed(1)} frames/s`);
      const gl = await page.evaluate(() => { const g = document.querySelector('#p3d canvas').getContext('webgl2'); const e = g && g.getExtension('WEBGL_debug_renderer_info'); return e ? g.getParameter(e.UNMASKED_RENDERER_WEBGL) : 'unknown'; });
      console.log(`# 3-D view, 3204 particles, full resolution: ${fps.fps.toFixed(1)} frames/s (${fps.frames} frames in ${fps.ms.toFixed(0)} ms; ${gl})`);
      writeFileSync(join(ART, 'fps-3d.json'), JSON.stringify({ particles: 3204, full: fps, moving, renderer: gl, load: readFileSync('/proc/loadavg', 'utf8').trim() }, null, 2) + '\n');
      assert.ok(fps.frames > 0);
      await shot(page, '15-particles-3d-3204.png', page.locator('.p3d'));
    });

    await t.test('clone and edit: the submit form holds the job\'s spec; submitting it runs the same physics', async (t2) => {
      if (needsEngine(t2)) return;
      const orig = await page.evaluate(() => window.spflow.app.page.job.spec);
      await page.click('#job-clone');
      await page.locator('#view-submit').waitFor({ state: 'visible' });
      const cloned = JSON.parse(await specText(page));
      assert.equal(cloned.derived, undefined, 'no derived block in the editable copy');
      assert.match(cloned.name, /\(copy\)$/);
      for (const k of ['mode', 'mesh', 'particles', 'steps', 'fluid', 'gravity']) assert.deepEqual(cloned[k], orig[k], `${k} cloned`);
      await shot(page, '16-clone-and-edit.png', page.locator('.submit-grid'));
      cloned.steps = 20;
      await setSpec(page, cloned);
      await page.click('#submit');
      await page.waitForURL(/#\/job\//, { timeout: 20000 });
      const id = decodeURIComponent(page.url().split('#/job/')[1]);
      const got = await page.evaluate(async (i) => (await fetch(`/api/v1/jobs/${i}`)).json(), id);
      for (const k of ['mode', 'mesh', 'particles', 'fluid', 'gravity']) assert.deepEqual(got.spec[k], orig[k], `${k} of the clone's job`);
      assert.equal(got.spec.steps, 20);
      await waitFor('the clone to finish', async () => (await page.textContent('#job-state')) === 'completed', { timeout: 120000, every: 250 });
    });

    await t.test('cancel a second job', async () => {
      await page.click('a[data-nav=submit]');
      await page.locator('#view-submit').waitFor({ state: 'visible' });
      const spec = structuredClone(exampleSpec);
      spec.name = 'e2e cancelled';
      spec.steps = Math.max(100000, STEPS * 1000);
      await setSpec(page, spec);
      await page.click('#submit');
      await page.waitForURL(/#\/job\//, { timeout: 20000 });
      const jobB = decodeURIComponent(page.url().split('#/job/')[1]);
      assert.notEqual(jobB, jobA);
      assert.equal(await page.getAttribute('#slice-canvas', 'data-drawn'), null, 'the slice of the last job is not shown');
      await waitFor('job B to start', async () => ['running', 'queued'].includes(await page.textContent('#job-state')), { timeout: 30000 });
      // Let it run a moment when it can, so the cancel exercises SIGTERM + checkpoint.
      await waitFor('job B to make progress', async () => {
        const st = await page.textContent('#job-state');
        const m = /·\s*([\d\u202f]+)\s*\//.exec(await page.textContent('#job-progress-text'));
        return st === 'running' && m && Number(m[1].replace(/\u202f/g, '')) > 0;
      }, { timeout: 60000 }).catch(() => {});
      assert.equal(await page.isEnabled('#job-cancel'), true, 'cancel is enabled');
      await page.click('#job-cancel');
      await waitFor('job B cancelled', async () => (await page.textContent('#job-state')) === 'cancelled', { timeout: 90000 });
      assert.equal(await page.isEnabled('#job-cancel'), false, 'cancel is disabled afterwards');
      await shot(page, '06-job-cancelled.png');
      // The queue shows both jobs live.
      await page.click('a[data-nav=queue]');
      await page.locator(`tr[data-job="${jobB}"] .badge`).waitFor();
      assert.equal(await page.textContent(`tr[data-job="${jobB}"] .badge`), 'cancelled');
      assert.equal(await page.textContent(`tr[data-job="${jobA}"] .badge`), 'completed');
      // Filter by state.
      await page.selectOption('#state-filter', 'cancelled');
      await waitFor('the filter', async () => (await page.locator('#jobs-body tr').count()) === 1 &&
        (await page.locator(`tr[data-job="${jobB}"]`).count()) === 1, { timeout: 10000 });
      await page.selectOption('#state-filter', '');
      await waitFor('all jobs again', async () => (await page.locator('#jobs-body tr').count()) >= 2, { timeout: 10000 });
      await shot(page, '07-queue.png');
      // Resume the cancelled job from its checkpoint, to a nearer end.
      await page.click(`tr[data-job="${jobB}"] a`);
      await page.locator('#view-job').waitFor({ state: 'visible' });
      await waitFor('resume enabled', async () => page.isEnabled('#job-resume'), { timeout: 15000 });
      // A too-small end is refused with the daemon's reason, nothing changes.
      const at = Number(/·\s*([\d\u202f]+)\s*\//.exec(await page.textContent('#job-progress-text'))[1].replace(/\u202f/g, ''));
      await page.fill('#resume-steps', '1');
      await page.click('#job-resume');
      if (at >= 1) {
        await waitFor('the refusal', async () => /steps/.test(await page.textContent('#flash')), { timeout: 10000 });
        assert.equal(await page.textContent('#job-state'), 'cancelled');
      }
      const end = at + 100;
      await page.fill('#resume-steps', String(end));
      await page.click('#job-resume');
      await waitFor('job B resumed and completed', async () => {
        const st = await page.textContent('#job-state');
        if (st === 'failed') throw new Error(await page.textContent('#job-error'));
        return st === 'completed';
      }, { timeout: 120000, every: 250 });
      assert.match(await page.textContent('#job-progress-text'), new RegExp(`${String(end).replace(/\B(?=(\d{3})+(?!\d))/g, '\u202f')} / `));
      // Delete it: confirm, back to the queue, the row and the record are gone.
      const before = await jobCount(page);
      page.once('dialog', (dlg) => dlg.accept());
      await page.click('#job-delete');
      await page.locator('#view-queue').waitFor({ state: 'visible', timeout: 15000 });
      await waitFor('the row to go', async () => (await page.locator(`tr[data-job="${jobB}"]`).count()) === 0, { timeout: 10000 });
      assert.equal(await jobCount(page), before - 1);
      const gone = await page.evaluate(async (id) => (await fetch(`/api/v1/jobs/${id}`)).status, jobB);
      assert.equal(gone, 404);
    });

    await t.test('an invalid spec shows the error at its field and submits nothing', async () => {
      await page.click('a[data-nav=submit]');
      await page.locator('#view-submit').waitFor({ state: 'visible' });
      const before = await jobCount(page);
      const spec = structuredClone(exampleSpec);
      spec.name = 'e2e invalid';
      spec.mesh = { ...spec.mesh, n: [7, ...spec.mesh.n.slice(1)] };
      await setSpec(page, spec);
      await page.click('#submit');
      const item = page.locator('#errors-list li[data-pointer^="/mesh/n"]').first();
      await item.waitFor({ timeout: 20000 });
      const text = await specText(page);
      const lines = text.split('\n');
      const valueLine = lines.findIndex((l) => /^\s*7,?\s*$/.test(l)) + 1;
      const keyLine = lines.findIndex((l) => /"n":\s*\[/.test(l)) + 1;
      const errLine = Number(await item.getAttribute('data-line'));
      assert.ok(errLine === valueLine || errLine === keyLine, `error placed on the field's line (${errLine}; value ${valueLine}, key ${keyLine})`);
      // Highlight and message on that line, and the gutter marks it.
      await page.locator(`#editor .cm-note[data-line="${errLine}"]`).waitFor();
      assert.ok((await page.locator('#editor .cm-err').count()) > 0, 'the field is highlighted');
      assert.equal(await page.locator('#editor .cm-errgutter .bad').nth(0).getAttribute('data-line'), String(Math.min(...(await page.locator('#errors-list li').evaluateAll((els) => els.map((e) => Number(e.dataset.line)))))));
      assert.match(await page.textContent('#submit-status'), /Nothing was submitted/);
      await sleep(1000);
      assert.equal(await jobCount(page), before, 'no job was created');
      assert.match(page.url(), /#\/submit/);
      await shot(page, '08-submit-invalid.png');
      // Clicking the message selects the field in the editor.
      await item.locator('button').click();
      const sel = await page.evaluate(() => window.spflow.editor.selectedText);
      assert.ok(sel.length > 0 && (sel.includes('7') || sel.includes('"n"')), `selection covers the field (${JSON.stringify(sel)})`);
      // Broken JSON never reaches the daemon.
      await page.evaluate(() => { const ed = window.spflow.editor; ed.value = ed.value.replace('{', '{,'); });
      await page.click('#submit');
      await page.locator('#submit-status.bad').waitFor();
      assert.match(await page.textContent('#errors-list'), /JSON syntax/);
      assert.equal(await jobCount(page), before, 'still no job');
    });

    await t.test('the editor completes and documents keys from the daemon\'s schema', async (t2) => {
      if (needsEngine(t2)) return;
      await page.click('a[data-nav=submit]');
      await page.locator('#view-submit').waitFor({ state: 'visible' });
      await setSpec(page, { schema: 'spflow/job/1', mode: 'navier_stokes', mesh: { n: [16, 16, 16] }, steps: 10 });
      // Completion at a new key of the top-level object: the schema's keys are offered.
      const line = page.locator('#editor .cm-line', { hasText: '"steps"' });
      await line.click();
      await page.keyboard.press('End');
      await page.keyboard.type(',\n"');
      await page.keyboard.press('Control+Space');
      const menu = page.locator('.cm-tooltip-autocomplete');
      await menu.waitFor({ timeout: 10000 });
      const options = await menu.locator('li').allTextContents();
      for (const k of ['particles', 'output', 'fluid']) assert.ok(options.some((o) => o.includes(k)), `completion offers ${k} (${options.join(', ')})`);
      await shot(page, '11-submit-completion.png', page.locator('.submit-grid'));
      await page.keyboard.press('Escape');
      // Hover documentation of a key.
      const key = page.locator('#editor .cm-line', { hasText: '"mesh"' });
      const kb = await key.boundingBox();
      await page.mouse.move(kb.x + 30, kb.y + kb.height / 2);
      const tip = page.locator('.cm-tooltip-hover');
      await tip.waitFor({ timeout: 10000 });
      assert.match(await tip.textContent(), /grid, periodic/, 'the hover shows the schema\'s description of mesh');
      assert.match(await tip.textContent(), /\/mesh: object; requires n/, 'and its type and rules');
      await shot(page, '12-submit-hover.png', page.locator('.submit-grid'));
      await page.mouse.move(0, 0);
    });

    await t.test('mode-specific plots: shear (eta_eff, stress_xy) and electrolyte (mobility, ion totals)', async (t2) => {
      const runs = {
        shear: { panels: ['eta_eff', 'stress_xy'], spec: { ...TINY, name: 'e2e shear', mode: 'shear', shear: { rate: 0.01 }, gravity: undefined, fluid: undefined, steps: 40 } },
        electrolyte: { panels: ['mobility', 'ions'], spec: { ...TINY, name: 'e2e electrolyte', mode: 'electrolyte', gravity: undefined, fluid: undefined, steps: 40,
          electrolyte: { salt: { debye_length: 3 }, field: { type: 'dc', E: [0.1, 0, 0] } },
          particles: { radius: 3, xi: 2, species: [{ count: 1, charge: 10 }] }, output: { every: 20, fields: ['velocity', 'phi', 'potential', 'charge', 'ions'] } } },
      };
      for (const [mode, run] of Object.entries(runs)) {
        await t2.test(mode, async (t3) => {
          const job = await page.evaluate(async (spec) => {
            const r = await fetch('/api/v1/jobs', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(spec) });
            return { status: r.status, body: await r.json() };
          }, run.spec);
          if (job.status === 422 && /not implemented/i.test(JSON.stringify(job.body))) { t3.skip(`the engine does not run mode ${mode} yet`); return; }
          assert.equal(job.status, 201, JSON.stringify(job.body));
          await page.evaluate((id) => { location.hash = `#/job/${encodeURIComponent(id)}`; }, job.body.id);
          const state = await waitFor(`${mode} job to finish`, async () => {
            const st = await page.textContent('#job-state');
            return ['completed', 'failed', 'cancelled'].includes(st) ? st : null;
          }, { timeout: 180000, every: 250 });
          if (state === 'failed') {
            const err = await page.textContent('#job-error');
            if (/not implemented/i.test(err)) { t3.skip(`the engine does not run mode ${mode} yet (${err.trim()})`); return; }
            assert.fail(`${mode} job failed: ${err}`);
          }
          for (const id of run.panels) {
            await page.locator(`#plot-${id} canvas`).waitFor({ timeout: 20000 });
            const n = await waitFor(`${id} line pixels`, async () => {
              const c = await colourPixels(page, `#plot-${id} canvas`, [0, 114, 178], 50);
              return c > 10 ? c : 0;
            }, { timeout: 20000 });
            assert.ok(n > 10, `${id} drawn`);
          }
          if (mode === 'shear') {
            assert.equal(await page.inputValue('#plot-x'), 'strain', 'shear plots against strain');
            const labels = await page.evaluate(() => window.spflow.app.page.plots.find((p) => p.panel.id === 'eta_eff').view.u.axes.map((a) => a.label));
            assert.equal(labels[0], 'strain γ = S t');
            assert.match(labels[1], /\[η\]$/, `η_eff axis in units of η (${labels[1]})`);
            shearJobs.push(job.body.id);
          }
          await shot(page, `09-plots-${mode}.png`, page.locator('#plots'));
        });
      }
    });

    await t.test('compare runs: tick jobs in the queue, overlay one observable of each', async (t2) => {
      if (needsEngine(t2)) return;
      if (!shearJobs.length) { t2.skip('no shear run'); return; }
      const more = await runJob(page, { ...TINY, name: 'e2e shear fast', mode: 'shear', shear: { rate: 0.02 }, gravity: undefined, fluid: undefined, steps: 40 });
      shearJobs.push(more.id);
      await page.click('a[data-nav=queue]');
      await page.locator('#view-queue').waitFor({ state: 'visible' });
      assert.equal(await page.isDisabled('#compare-btn'), true, 'nothing ticked: no compare');
      for (const id of shearJobs) {
        await page.locator(`tr[data-job="${id}"] input.pick`).waitFor({ timeout: 15000 });
        await page.check(`tr[data-job="${id}"] input.pick`);
      }
      await page.click('#compare-btn');
      await page.locator('#view-compare').waitFor({ state: 'visible' });
      await waitFor('the overlay', async () => (await page.getAttribute('#cmp-plot', 'data-series')) !== null, { timeout: 20000 });
      assert.equal(await page.inputValue('#cmp-obs'), 'eta_eff', 'shear runs compare η_eff');
      assert.equal(await page.inputValue('#cmp-x'), 'strain');
      const legend = await page.locator('#cmp-plot .u-legend .u-series .u-label').allTextContents();
      assert.ok(legend.includes('e2e shear') && legend.includes('e2e shear fast'), `legend by job name (${legend.join(', ')})`);
      for (const c of [[0, 114, 178], [213, 94, 0]]) {
        const n = await waitFor(`line pixels ${c}`, async () => { const k = await colourPixels(page, '#cmp-plot canvas', c, 40); return k > 20 ? k : 0; }, { timeout: 10000 });
        assert.ok(n > 20, `each run is drawn (${c}: ${n})`);
      }
      await shot(page, '17-compare.png');
      // Another observable of the same runs.
      await page.selectOption('#cmp-obs', 'stress_xy');
      await waitFor('stress overlay', async () => /σxy/.test(await page.textContent('#cmp-plot .u-title')), { timeout: 10000 });
    });

    await t.test('the page used exactly one EventSource', async () => {
      assert.equal(await page.evaluate(() => window.__esCount), 1);
      assert.equal(await page.getAttribute('#conn', 'data-status'), 'live');
    });

    await t.test('sign-out and an expired session bring the token form back', async () => {
      await page.click('#logout');
      await page.locator('#view-login').waitFor({ state: 'visible' });
      assert.equal(await page.getAttribute('#conn', 'data-status'), 'stopped', 'the stream is closed when signed out');
      await page.fill('#token', d.token);
      await page.click('#login-form button[type=submit]');
      await page.locator('#view-login').waitFor({ state: 'hidden' });
      assert.match(await page.locator('.view:not([hidden])').getAttribute('id'), /view-(job|queue|compare)/, 'back where we were');
      // The daemon forgets us (cookie gone): the next request gets 401 and the form comes back.
      await ctx.clearCookies();
      await page.click('a[data-nav=queue]');
      await page.locator('#view-login').waitFor({ state: 'visible', timeout: 15000 });
      await page.fill('#token', d.token);
      await page.click('#login-form button[type=submit]');
      await page.locator('#view-queue').waitFor({ state: 'visible', timeout: 15000 });
    });

    await t.test('without the event stream the page polls with back-off and still updates', async () => {
      const p2 = await ctx.newPage();
      p2.on('pageerror', (e) => pageErrors.push(String(e)));
      await p2.route('**/api/v1/events', (route) => route.abort());
      await p2.goto(d.base + '/');
      await p2.locator('#view-queue').waitFor({ state: 'visible', timeout: 15000 });
      await waitFor('polling mode', async () => (await p2.getAttribute('#conn', 'data-status')) === 'polling', { timeout: 45000 });
      const job = await p2.evaluate(async (spec) => {
        const r = await fetch('/api/v1/jobs', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(spec) });
        return r.json();
      }, { ...TINY, name: 'e2e polled', steps: 60 });
      const badge = p2.locator(`tr[data-job="${job.id}"] .badge`);
      await badge.waitFor({ timeout: 60000 });
      await waitFor('the polled job to complete in the queue', async () => (await badge.textContent()) === 'completed', { timeout: 120000, every: 250 });
      assert.equal(await p2.getAttribute(`tr[data-job="${job.id}"] .bar`, 'aria-valuenow'), '100');
      assert.equal(await p2.locator('#jobs-body tr').first().getAttribute('data-job'), job.id, 'the newest job is on top');
      await shot(p2, '10-queue-polling.png');
      await p2.close();
    });

    assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
  } finally {
    await ctx.close().catch(() => {});
    rmSync(userData, { recursive: true, force: true });
    await d.stop();
    if (process.exitCode) {
      const { out, err } = d.logs();
      console.log('daemon stdout (tail):\n' + out.slice(-3000) + '\ndaemon stderr (tail):\n' + err.slice(-3000));
    }
  }
});
