// Which observables the job page plots, and the column store that merges the
// initial GET /observables answer with the rows streamed in progress events.
// uPlot draws; this module only decides what and keeps the numbers.
//
// Observable names: job-spec.md "Observables".  Pure, no DOM (web/test/plots.test.mjs).

/**
 * Plot panels for a job of `mode` given the observable names the run has.
 * Returns [{id, title, series: [name, ...], ylabel}] — only panels with at
 * least one series present.  The x axis is `time` when present, else `step`.
 */
export function plotPanels(mode, names) {
  const have = new Set(names || []);
  const pick = (list) => list.filter((n) => have.has(n));
  const panels = [
    { id: 'kinetic_energy', title: 'Kinetic energy', series: pick(['kinetic_energy']) },
    { id: 'vp', title: 'Mean particle velocity', series: pick(['vp_x', 'vp_y', 'vp_z']) },
    // thermal runs: the temperature from the particle velocities (kT_particles, per species kT_particles_0, ...)
    { id: 'kT', title: 'Particle temperature', series: [...have].filter((n) => /^kT_/.test(n)).sort() },
  ];
  if (mode === 'shear') {
    panels.push({ id: 'eta_eff', title: 'Effective viscosity', series: pick(['eta_eff', 'eta_einstein']) });
    panels.push({ id: 'stress_xy', title: 'Shear stress σxy', series: pick(['stress_xy']) });
  } else if (mode === 'electrolyte') {
    panels.push({ id: 'mobility', title: 'Mobility (vp_x / E_x)', series: [...have].filter((n) => /^mobility/.test(n)).sort() });
    panels.push({ id: 'ions', title: 'Ion totals', series: ionSeries(have) });
  }
  return panels.filter((p) => p.series.length > 0);
}

/** Per-species ion totals (names like ion_total_0, ions_0, n_ion_1, total_ion_charge last). */
function ionSeries(have) {
  const per = [...have].filter((n) => /^(ion_total|ions?_\d|n_ion|ion_\d)/.test(n)).sort();
  if (have.has('total_ion_charge')) per.push('total_ion_charge');
  return per;
}

/** The x column: 'time' if the run reports it, else 'step'. */
export function xName(names) {
  return (names || []).includes('time') ? 'time' : 'step';
}

/** The x columns offered: step, time, and strain when the run has it (mode shear). */
export function xChoices(names) {
  const have = new Set(names || []);
  return ['step', 'time', 'strain'].filter((n) => n === 'step' || have.has(n));
}

/** The default x: strain for shear runs, else time (else step). */
export function defaultX(mode, names) {
  const c = xChoices(names);
  if (mode === 'shear' && c.includes('strain')) return 'strain';
  return c.includes('time') ? 'time' : 'step';
}

/**
 * Every observable but the x columns, grouped for the picker:
 * [{group, names: [...]}] (groups: energy and divergence, fluid, particles,
 * forces, shear, electrolyte, other), names sorted within a group.
 */
export function observableGroups(names) {
  const rules = [
    ['energy and divergence', /^(kinetic_energy|max_divergence)/],
    ['fluid', /^mean_velocity_/],
    ['particle motion', /^(vp|wp)_/],
    ['thermal', /^kT_/],
    ['hydrodynamic force and torque', /^(fh|th)_/],
    ['shear', /^(shear_rate|stress_|eta_|wall_gap)/],
    ['electrolyte', /^(total_|ion_|free_energy|mobility)/],
  ];
  const out = rules.map(([group]) => ({ group, names: [] }));
  const other = { group: 'other', names: [] };
  for (const n of names || []) {
    if (n === 'step' || n === 'time' || n === 'strain') continue;
    const k = rules.findIndex(([, re]) => re.test(n));
    (k >= 0 ? out[k] : other).names.push(n);
  }
  for (const g of [...out, other]) g.names.sort();
  return [...out, other].filter((g) => g.names.length);
}

/**
 * The default "from" step of the plots: the summary's averaging window when
 * there is a summary, else a quarter of the run once the run has got past it
 * (the window summary.json will use), else 0.
 */
export function defaultFrom(summary, steps, lastStep) {
  if (summary && Number.isFinite(Number(summary.average_from_step))) return Number(summary.average_from_step);
  const q = Math.floor(Number(steps) / 4);
  return Number.isFinite(q) && q > 0 && Number(lastStep) > 2 * q ? q : 0;
}

/** {mean, stderr, from} of one observable from summary.json, or null. */
export function bandFor(summary, name) {
  const a = summary && summary.averages && summary.averages[name];
  if (!a || a.mean === null || a.mean === undefined || !Number.isFinite(Number(a.mean))) return null;
  const se = Number(a.stderr);
  return { mean: Number(a.mean), stderr: Number.isFinite(se) ? se : 0, from: Number(summary.average_from_step) || 0 };
}

/**
 * The y scale distribution for a log view: 3 (log10) when every value is
 * positive, else 4 (asinh, linear near 0) so signed series still draw.
 */
export function logDistr(columns) {
  for (const col of columns || []) for (const v of col || []) if (v !== null && v !== undefined && !(v > 0)) return 4;
  return 3;
}

/** Linear threshold for asinh scales: a small fraction of the largest |value|. */
export function asinhLinear(columns) {
  let m = 0;
  for (const col of columns || []) for (const v of col || []) if (v !== null && Number.isFinite(v)) m = Math.max(m, Math.abs(v));
  return m > 0 ? m * 1e-3 : 1;
}

/**
 * Overlay one observable of several runs on one x axis (the compare view):
 * runs = [{label, x: [...], y: [...]}] -> {data: [[x...], [y_run1...], ...], labels}
 * on the union of the x values, nulls where a run has no sample.
 */
export function overlay(runs) {
  const xs = [...new Set(runs.flatMap((r) => r.x.filter((v) => v !== null && Number.isFinite(v))))].sort((a, b) => a - b);
  const at = new Map(xs.map((v, k) => [v, k]));
  const cols = runs.map((r) => {
    const col = new Array(xs.length).fill(null);
    r.x.forEach((v, k) => { if (at.has(v)) col[at.get(v)] = r.y[k] ?? null; });
    return col;
  });
  return { data: [xs, ...cols], labels: runs.map((r) => r.label) };
}

/**
 * Columns of observables keyed by step, fed from both sources:
 *   load({names, columns})   the GET /jobs/{id}/observables answer
 *   addRow(step, time, obs)  one progress event (step, time, observables map)
 * Rows are unique by step (the later write wins) and kept in step order.
 * `maxRows` caps memory by thinning to every other row when exceeded.
 */
export class SeriesStore {
  constructor({ maxRows = 20000 } = {}) {
    this.maxRows = maxRows;
    this.names = new Set(['step']);
    this.rows = new Map();        // step -> {name: value}
    this.sorted = null;           // cached sorted steps
    this.version = 0;
  }

  get lastStep() {
    const s = this.steps();
    return s.length ? s[s.length - 1] : null;
  }

  steps() {
    if (!this.sorted) this.sorted = [...this.rows.keys()].sort((a, b) => a - b);
    return this.sorted;
  }

  _put(step, obj) {
    if (!Number.isFinite(step)) return;
    const prev = this.rows.get(step);
    if (!prev) this.sorted = null;
    this.rows.set(step, prev ? { ...prev, ...obj } : obj);
    for (const k of Object.keys(obj)) this.names.add(k);
    this.version++;
  }

  load(answer) {
    if (!answer || !answer.columns) return;
    const cols = answer.columns;
    const names = answer.names || Object.keys(cols);
    const stepCol = cols.step;
    if (!Array.isArray(stepCol)) return;
    for (let k = 0; k < stepCol.length; k++) {
      const row = {};
      for (const n of names) if (Array.isArray(cols[n])) row[n] = cols[n][k];
      this._put(Number(stepCol[k]), row);
    }
    this._thin();
  }

  addRow(step, time, observables) {
    const row = { ...(observables || {}) };
    row.step = step;
    if (time !== undefined && time !== null) row.time = time;
    this._put(Number(step), row);
    this._thin();
  }

  _thin() {
    if (this.rows.size <= this.maxRows) return;
    const s = this.steps();
    for (let k = 1; k < s.length - 1; k += 2) this.rows.delete(s[k]);
    this.sorted = null;
  }

  /**
   * uPlot data [[x...], [y1...], ...] for the named series; missing values are
   * null.  Rows before `fromStep` are left out (the start-up transient).
   */
  data(xname, series, fromStep = null) {
    let s = this.steps();
    if (fromStep !== null && fromStep !== undefined && Number.isFinite(Number(fromStep))) {
      const f = Number(fromStep);
      let k = 0;
      while (k < s.length && s[k] < f) k++;
      if (k) s = s.slice(k);
    }
    const xs = new Array(s.length);
    const ys = series.map(() => new Array(s.length));
    for (let k = 0; k < s.length; k++) {
      const row = this.rows.get(s[k]);
      const xv = row[xname];
      xs[k] = xv === undefined || xv === null ? null : Number(xv);
      series.forEach((n, j) => {
        const v = row[n];
        ys[j][k] = v === undefined || v === null || !Number.isFinite(Number(v)) ? null : Number(v);
      });
    }
    // uPlot needs a strictly usable x: drop rows whose x is missing.
    if (xs.some((v) => v === null)) {
      const keep = xs.map((v) => v !== null);
      return [xs.filter((_, k) => keep[k]), ...ys.map((col) => col.filter((_, k) => keep[k]))];
    }
    return [xs, ...ys];
  }
}

/** Series colours (Okabe–Ito, colour-blind safe). */
export const SERIES_COLORS = ['#0072b2', '#d55e00', '#009e73', '#cc79a7', '#e69f00', '#56b4e9', '#000000'];
