// The job page's parameters panel: the resolved spec and its `derived` block
// (job-spec.md) as groups of readable rows with units (lengths in dx, times
// in tau = rho dx^2 / eta), and the grouping of the file manifest.
//
// Pure, no DOM (web/test/params.test.mjs).

import { formatValue, formatCount } from './format.js';

const num = (v) => (typeof v === 'number' && Number.isFinite(v) ? v : null);
const steps = (n) => (Number(n) === 1 ? 'every step' : `${formatCount(n)} steps`);
const vec = (v, f = formatValue) => (Array.isArray(v) ? `(${v.map((x) => f(x)).join(', ')})` : '—');

/**
 * Rows of the panel: [{group, rows: [{key, label, value, unit, title}]}].
 * `spec` is the resolved spec (GET /jobs/{id} .spec); missing parts are skipped.
 */
export function paramGroups(spec) {
  if (!spec || typeof spec !== 'object') return [];
  const d = spec.derived || {};
  const mesh = spec.mesh || {};
  const n = Array.isArray(mesh.n) ? mesh.n : null;
  const dx = num(mesh.dx) ?? 1;
  const fluid = spec.fluid || {};
  const rho = num(fluid.rho) ?? 1, eta = num(fluid.eta) ?? 1;
  const tau = rho * dx * dx / eta;
  const dt = num(d.dt) ?? (num(spec.time && spec.time.dt));
  const groups = [];
  const g = (group, rows) => { const r = rows.filter((x) => x && x.value !== undefined && x.value !== null); if (r.length) groups.push({ group, rows: r }); };
  const row = (key, label, value, unit = '', title = '') => ({ key, label, value, unit, title });

  g('Run', [
    row('mode', 'mode', spec.mode),
    row('steps', 'steps', formatCount(spec.steps)),
    row('dt', 'time step Δt', dt !== null ? formatValue(dt) : null, 'τ', spec.time && spec.time.dt === 'auto' ? `auto × ${spec.time.factor ?? 1} (viscous limit ${formatValue(d.dt_viscous)})` : 'given'),
    row('t_end', 'run length', dt !== null && spec.steps ? formatValue(dt * spec.steps) : null, 'τ'),
    row('tau', 'time unit τ = ρ dx²/η', formatValue(tau), '', 'times are in units of ρ dx²/η'),
    row('seed', 'seed', spec.seed),
  ]);
  g('Grid and fluid', [
    row('n', 'grid', n ? n.join(' × ') : null),
    row('dx', 'grid spacing dx', formatValue(dx)),
    row('box', 'box L', Array.isArray(d.box) ? d.box.map((x) => formatValue(x / dx)).join(' × ') : (n ? n.join(' × ') : null), 'dx'),
    row('rho', 'density ρ', formatValue(rho)),
    row('eta', 'viscosity η', formatValue(eta)),
    row('advection', 'advection', fluid.advection === false ? 'off (Stokes)' : 'on (Navier–Stokes)'),
    row('fix_cell', 'fix cell x, y, z', Array.isArray(fluid.fix_cell) ? fluid.fix_cell.map((b) => (b ? 'on' : 'off')).join(', ') : null),
  ]);
  const p = spec.particles;
  if (p && Array.isArray(p.species)) {
    const count = p.species.reduce((a, s) => a + (Number(s.count) || 0), 0);
    const rows = [
      row('count', 'particles', formatCount(count)),
      row('radius', 'radius a', formatValue(p.radius / dx), 'dx'),
      row('xi', 'interface ξ', formatValue(p.xi / dx), 'dx'),
      row('phi', 'volume fraction φ', num(d.volume_fraction) !== null ? formatValue(d.volume_fraction) : null),
      row('re', 'Reynolds number', num(d.reynolds) !== null ? formatValue(d.reynolds) : null, '', '2 a U ρ / η'),
      row('init', 'initial configuration', p.init && p.init.type),
      row('lj', 'pair potential', p.lj ? `LJ ${p.lj.powers}, ε = ${formatValue(p.lj.epsilon)}, ${p.lj.truncate}` : null),
    ];
    p.species.forEach((s, k) => {
      const bits = [`${formatCount(s.count)}×`];
      if (s.radius !== undefined && s.radius !== p.radius) bits.push(`a = ${formatValue(s.radius / dx)} dx`);
      if (s.mass_ratio !== undefined && s.mass_ratio !== 1) bits.push(`ρp/ρ = ${formatValue(s.mass_ratio)}`);
      if (s.charge) bits.push(`Z = ${formatValue(s.charge)} e`);
      if (s.motion === 'fixed') bits.push('fixed');
      if (Array.isArray(s.force) && s.force.some((x) => x)) bits.push(`F = ${vec(s.force)}`);
      rows.push(row(`species_${k}`, `species ${k}`, bits.join(', ')));
    });
    g('Particles', rows);
  }
  if (spec.gravity && num(spec.gravity.g)) g('Gravity', [row('g', 'g', formatValue(spec.gravity.g), 'dx/τ²'), row('dir', 'direction', spec.gravity.direction)]);
  if (spec.mode === 'shear' && spec.shear) {
    const S = num(spec.shear.rate);
    g('Shear', [
      row('rate', 'shear rate S', S !== null ? formatValue(S) : null, '1/τ'),
      row('strain', 'total strain S t', S !== null && dt !== null && spec.steps ? formatValue(S * dt * spec.steps) : null),
      row('method', 'method', spec.shear.method),
    ]);
  }
  if (spec.mode === 'electrolyte' && spec.electrolyte) {
    const e = spec.electrolyte;
    const rows = [
      row('kT', 'kT', formatValue(e.kT ?? 1)),
      row('salt', 'salt', e.salt ? `valence ${vec(e.salt.valence)}` : 'salt-free (counter-ions only)'),
      row('debye', 'Debye length λ_D', num(d.debye_length) ? formatValue(d.debye_length / dx) : (d.debye_length === null ? '∞' : null), 'dx'),
      row('kappa_a', 'κa', num(d.kappa_a) !== null ? formatValue(d.kappa_a) : null),
      row('bjerrum', 'Bjerrum length l_B', num(d.bjerrum_length) !== null ? formatValue(d.bjerrum_length / dx) : null, 'dx'),
      row('field', 'field E', e.field ? `${e.field.type} ${vec(e.field.E)}${e.field.frequency ? `, f = ${formatValue(e.field.frequency)}` : ''}` : 'none', e.field ? 'kT/(e dx)' : ''),
    ];
    if (Array.isArray(d.zeta_dh) && p && Array.isArray(p.species)) {
      rows.push(row('zeta', 'ζ (Debye–Hückel) per species', p.species.map((_, k) => formatValue(d.zeta_dh[k])).join(', '), 'kT/e'));
    }
    g('Electrolyte', rows);
  }
  const o = spec.output || {};
  g('Output', [
    row('every', 'snapshots', o.every !== undefined ? steps(o.every) : null),
    row('obs_every', 'observables', o.observables_every !== undefined ? steps(o.observables_every) : null),
    row('fields', 'fields', Array.isArray(o.fields) ? o.fields.join(', ') : null),
    row('formats', 'formats', Array.isArray(o.formats) ? o.formats.join(', ') : null),
    row('ckpt', 'checkpoints', o.checkpoint_every !== undefined ? (o.checkpoint_every ? steps(o.checkpoint_every) : 'at the end only') : null),
  ]);
  return groups;
}

/**
 * Group the file manifest for display: results (spec, summary, observables,
 * log), trajectory analysis (msd.csv, vacf.csv, analysis.json), fields
 * (result.h5 + .xmf), checkpoint, and each numbered series
 * (vtk/fields_00000020.vti, ...) collapsed into one entry with its members.
 * Returns [{id, title, files: [...], size, series: bool}] in a fixed order.
 */
export function groupFiles(files) {
  const groups = new Map();
  const add = (id, title, f, series = false) => {
    if (!groups.has(id)) groups.set(id, { id, title, files: [], size: 0, series });
    const g = groups.get(id);
    g.files.push(f);
    g.size += Number(f.size) || 0;
  };
  for (const f of files || []) {
    const name = String(f.name);
    const m = /^(?:(.*)\/)?([^/]*?)_?(\d{4,})\.([a-z0-9]+)$/i.exec(name);
    if (m) {
      const dir = m[1] ? m[1] + '/' : '';
      add(`series:${dir}${m[2]}.${m[4]}`, `${dir}${m[2]}_*.${m[4]}`, f, true);
    } else if (/^checkpoint/.test(name)) add('checkpoint', 'checkpoint', f);
    else if (/^(msd\.csv|vacf\.csv|analysis\.json)$/.test(name)) add('analysis', 'trajectory analysis (MSD, VACF)', f);
    else if (/^result\./.test(name)) add('fields', 'fields and particles (HDF5 + XDMF)', f);
    else if (/\.pvd$/.test(name)) add('vtk-index', 'VTK series index (ParaView)', f);
    else add('results', 'results', f);
  }
  const order = (g) => ({ results: 0, analysis: 1, fields: 2, 'vtk-index': 3, checkpoint: 9 }[g.id] ?? 5);
  const out = [...groups.values()];
  for (const g of out) {
    g.files.sort((a, b) => (Number(a.step) || 0) - (Number(b.step) || 0) || String(a.name).localeCompare(String(b.name)));
  }
  return out.sort((a, b) => order(a) - order(b) || a.id.localeCompare(b.id));
}

/** The names to request in one archive for a group ("download all" = every file). */
export function archiveNames(groups, ids) {
  const want = ids ? new Set(ids) : null;
  return groups.filter((g) => !want || want.has(g.id)).flatMap((g) => g.files.map((f) => f.name));
}
