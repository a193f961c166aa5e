// The pure helpers behind the second round of the page (issue 16): units and
// labels, the parameters panel and file groups, plot windows and bands, the
// diverging colour map and bilinear display, slice axes and arrows, and the
// 3-D view's frames.
import test from 'node:test';
import assert from 'node:assert/strict';
import { unitOf, labelOf, axisLabel, isSigned } from '../js/units.js';
import { paramGroups, groupFiles, archiveNames } from '../js/params.js';
import { SeriesStore, xChoices, defaultX, observableGroups, defaultFrom, bandFor, logDistr, overlay } from '../js/plots.js';
import { COOLWARM, VIRIDIS, mapFor, resampleBilinear, lutIndex } from '../js/colormap.js';
import { axisTicks, cellToCoord, arrowField, planeAxisNames } from '../js/slice.js';
import { packFrame, frameSpeeds, frameColours, syntheticFrame } from '../js/particles3d.js';

test('units and labels of observables', () => {
  assert.equal(unitOf('time'), 'τ');
  assert.equal(unitOf('vp_y_1'), 'dx/τ');
  assert.equal(unitOf('stress_xy'), 'η/τ');
  assert.equal(unitOf('eta_eff'), 'η');
  assert.equal(unitOf('free_energy_ideal'), 'kT');
  assert.equal(unitOf('no_such_thing'), '');
  assert.equal(labelOf('vp_x_1'), 'particle velocity v_x (species 1)');
  assert.equal(axisLabel('time'), 'time t [τ]');
  assert.equal(axisLabel('strain'), 'strain γ = S t', 'dimensionless: no brackets');
  assert.equal(axisLabel('step'), 'step');
  assert.equal(isSigned('u', '0'), true);
  assert.equal(isSigned('u', 'mag'), false);
  assert.equal(isSigned('phi'), false);
  assert.equal(isSigned('potential'), true);
  assert.equal(isSigned('ion_0'), false);
});

const SPEC = {
  schema: 'spflow/job/1', name: 't', mode: 'shear', mesh: { n: [16, 32, 16], dx: 0.5 },
  fluid: { rho: 2, eta: 0.5, advection: true, fix_cell: [false, true, false] }, shear: { rate: 0.01, method: 'walls' },
  particles: { radius: 3, xi: 1, species: [{ count: 2, mass_ratio: 1, radius: 3 }, { count: 1, radius: 2, charge: 5 }], init: { type: 'random' } },
  time: { dt: 'auto', factor: 1 }, steps: 1000, output: { every: 100, fields: ['velocity', 'phi'], formats: ['hdf5'], checkpoint_every: 0, observables_every: 1 }, seed: 1,
  derived: { dt: 0.05, dt_viscous: 0.05, box: [8, 16, 8], volume_fraction: 0.1234, reynolds: 0.18 },
};

test('parameters panel: lengths in dx, times in tau, derived numbers', () => {
  const g = paramGroups(SPEC);
  const get = (group, key) => g.find((x) => x.group === group).rows.find((r) => r.key === key);
  assert.deepEqual(g.map((x) => x.group), ['Run', 'Grid and fluid', 'Particles', 'Shear', 'Output']);
  assert.equal(get('Run', 'dt').value, '0.05');
  assert.equal(get('Run', 'dt').unit, 'τ');
  assert.equal(get('Run', 't_end').value, '50', '1000 steps x 0.05');
  assert.equal(get('Run', 'tau').value, '1', 'rho dx^2 / eta = 2 * 0.25 / 0.5');
  assert.equal(get('Grid and fluid', 'box').value, '16 × 32 × 16', 'box in dx (L / dx)');
  assert.equal(get('Grid and fluid', 'box').unit, 'dx');
  assert.equal(get('Particles', 'radius').value, '6', 'a = 3 length units = 6 dx');
  assert.equal(get('Particles', 'count').value, '3');
  assert.equal(get('Particles', 'phi').value, '0.1234');
  assert.match(get('Particles', 'species_1').value, /a = 4 dx.*Z = 5 e/);
  assert.equal(get('Shear', 'strain').value, '0.5', 'S dt steps');
  assert.equal(get('Output', 'ckpt').value, 'at the end only');
  assert.equal(get('Output', 'obs_every').value, 'every step');
  assert.equal(get('Output', 'every').value, '100 steps');
  const el = paramGroups({ ...SPEC, mode: 'electrolyte', shear: undefined, electrolyte: { kT: 1, salt: { valence: [1, -1] }, field: { type: 'dc', E: [0.1, 0, 0] } },
    derived: { ...SPEC.derived, debye_length: 2, kappa_a: 1.5, bjerrum_length: 0.25, zeta_dh: [1.1, 2.2] } });
  const e = el.find((x) => x.group === 'Electrolyte').rows;
  assert.equal(e.find((r) => r.key === 'debye').value, '4', 'lambda_D = 2 length units = 4 dx');
  assert.equal(e.find((r) => r.key === 'kappa_a').value, '1.5');
  assert.equal(e.find((r) => r.key === 'zeta').value, '1.1, 2.2');
  assert.deepEqual(paramGroups(null), []);
});

test('file groups: snapshot series collapsed, fixed order', () => {
  const f = (name, step = null, size = 10) => ({ name, step, size });
  const files = [f('vtk/fields_00000020.vti', 20), f('vtk/fields_00000000.vti', 0), f('vtk/particles_00000000.vtp', 0), f('result.h5', null, 100),
    f('result.xmf'), f('summary.json'), f('checkpoint.h5', 20), f('vtk/fields.pvd'), f('log.txt'),
    f('msd.csv'), f('analysis.json'), f('vacf.csv')];
  const g = groupFiles(files);
  assert.deepEqual(g.map((x) => x.id), ['results', 'analysis', 'fields', 'vtk-index', 'series:vtk/fields.vti', 'series:vtk/particles.vtp', 'checkpoint']);
  assert.deepEqual(g.find((x) => x.id === 'analysis').files.map((x) => x.name), ['analysis.json', 'msd.csv', 'vacf.csv']);
  const series = g.find((x) => x.id === 'series:vtk/fields.vti');
  assert.equal(series.series, true);
  assert.equal(series.title, 'vtk/fields_*.vti');
  assert.deepEqual(series.files.map((x) => x.step), [0, 20], 'members in step order');
  assert.equal(g.find((x) => x.id === 'fields').size, 110);
  assert.deepEqual(archiveNames(g, ['fields']).sort(), ['result.h5', 'result.xmf']);
  assert.equal(archiveNames(g).length, files.length);
});

test('plot windows: x choices, from step, bands, log distribution, overlay', () => {
  assert.deepEqual(xChoices(['step', 'time', 'eta_eff']), ['step', 'time']);
  assert.deepEqual(xChoices(['step', 'time', 'strain']), ['step', 'time', 'strain']);
  assert.equal(defaultX('shear', ['step', 'time', 'strain']), 'strain');
  assert.equal(defaultX('navier_stokes', ['step', 'time', 'strain']), 'time');
  const g = observableGroups(['step', 'time', 'strain', 'eta_eff', 'vp_x', 'kinetic_energy', 'zzz', 'mobility_x', 'kT_particles']);
  assert.deepEqual(g.map((x) => x.group), ['energy and divergence', 'particle motion', 'thermal', 'shear', 'electrolyte', 'other']);
  assert.deepEqual(defaultFrom({ average_from_step: 250 }, 1000, 1000), 250);
  assert.equal(defaultFrom(null, 1000, 300), 0, 'early in a run: everything');
  assert.equal(defaultFrom(null, 1000, 600), 250, 'past half: the window summary.json will use');
  assert.deepEqual(bandFor({ average_from_step: 5, averages: { eta_eff: { mean: 1.1, stderr: 0.02 } } }, 'eta_eff'), { mean: 1.1, stderr: 0.02, from: 5 });
  assert.equal(bandFor({ averages: { eta_eff: { mean: null, stderr: null } } }, 'eta_eff'), null);
  assert.equal(logDistr([[1, 2, null], [3]]), 3);
  assert.equal(logDistr([[1, -2]]), 4, 'signed: asinh');
  const s = new SeriesStore();
  s.load({ names: ['step', 'time', 'a'], columns: { step: [0, 10, 20, 30], time: [0, 1, 2, 3], a: [9, 1, 2, 3] } });
  assert.deepEqual(s.data('time', ['a'], 15), [[2, 3], [2, 3]], 'rows before the from step are left out');
  assert.deepEqual(s.data('time', ['a'], null)[1], [9, 1, 2, 3]);
  const o = overlay([{ label: 'A', x: [0, 1, 2], y: [1, 2, 3] }, { label: 'B', x: [1, 3], y: [5, 6] }]);
  assert.deepEqual(o.data, [[0, 1, 2, 3], [1, 2, 3, null], [null, 5, null, 6]]);
  assert.deepEqual(o.labels, ['A', 'B']);
});

test('colour maps: diverging centred on zero, sequential for magnitudes; bilinear display', () => {
  assert.deepEqual([...COOLWARM.slice(0, 3)], [0x3b, 0x4c, 0xc0]);
  assert.deepEqual([...COOLWARM.slice(765)], [0xb4, 0x04, 0x26]);
  const mid = COOLWARM.slice(3 * 128, 3 * 128 + 3);
  assert.ok(Math.abs(mid[0] - mid[2]) < 6 && mid[0] > 200, `the middle is light grey (${[...mid]})`);
  const m = mapFor(true, -0.2, 1);
  assert.deepEqual([m.lo, m.hi, m.name], [-1, 1, 'coolwarm']);
  assert.equal(lutIndex(0, m.lo, m.hi), 128, 'zero maps to the middle');
  const v = mapFor(false, 0.1, 0.9);
  assert.deepEqual([v.lo, v.hi, v.lut], [0.1, 0.9, VIRIDIS]);
  // 2x2 -> 4x4: corners keep the node values, the middle is the mean.
  const r = resampleBilinear(new Float32Array([0, 1, 2, 3]), 2, 2, 2);
  assert.equal(r.length, 16);
  assert.equal(r[0], 0);
  assert.equal(r[15], 3);
  assert.ok(Math.abs(r[5] - 0.75) < 1e-6, `pixel (1,1) at node position 0.25, 0.25: ${r[5]}`);
  const row = [...resampleBilinear(new Float32Array([0, 4]), 1, 2, 4).slice(0, 8)];
  assert.deepEqual(row, [0, 0, 0.5, 1.5, 2.5, 3.5, 4, 4], 'linear between the nodes, held beyond');
});

test('slice axes in physical coordinates and in-plane arrows', () => {
  const t = axisTicks(32, 1);
  assert.deepEqual(t.map((x) => x.value), [0, 10, 20, 30]);
  assert.equal(t[1].cell, 10.5, 'node 10 sits at the centre of cell 10');
  assert.deepEqual(axisTicks(16, 0.5).map((x) => x.value), [0, 2, 4, 6]);
  assert.equal(cellToCoord(10.5, 2), 20);
  assert.deepEqual(planeAxisNames('y'), { col: 'x', row: 'z' });
  const ux = new Float32Array(16).fill(1), uy = new Float32Array(16).fill(0);
  uy[3 * 4 + 3] = 1;                       // sampled: the block centres are nodes 1 and 3
  const a = arrowField(ux, uy, 4, 4, 2);
  assert.equal(a.arrows.length, 4, 'one arrow per 2x2 block');
  assert.deepEqual(a.arrows[0], { cx: 1.5, cy: 1.5, vx: 1, vy: 0 });
  assert.ok(Math.abs(a.vmax - Math.SQRT2) < 1e-6);
});

test('3-D frames: packing, speeds with the minimum image, colours', () => {
  const f0 = packFrame({ step: 0, time: 0, particles: [{ r: [1, 1, 1], radius: 2, species: 0 }, { r: [9.5, 5, 5], radius: 3, species: 1 }] });
  const f1 = packFrame({ step: 10, time: 2, particles: [{ r: [2, 1, 1], radius: 2, species: 0 }, { r: [0.5, 5, 5], radius: 3, species: 1 }] });
  assert.equal(f0.n, 2);
  assert.deepEqual([...f0.radius], [2, 3]);
  const sp = frameSpeeds(f1, f0, [10, 10, 10]);
  assert.ok(Math.abs(sp[0] - 0.5) < 1e-6);
  assert.ok(Math.abs(sp[1] - 0.5) < 1e-6, `crossing the periodic boundary is a step of 1, not 9 (${sp[1]})`);
  assert.equal(frameSpeeds(f1, null, [10, 10, 10]), null);
  const bySpecies = frameColours(f1, 'species', null);
  assert.equal(bySpecies.legend.length, 2);
  assert.notDeepEqual([...bySpecies.colors.slice(0, 3)], [...bySpecies.colors.slice(3, 6)]);
  const bySpeed = frameColours(f1, 'speed', new Float32Array([0, 1]));
  assert.deepEqual(bySpeed.range, [0, 1]);
  assert.ok(Math.abs(bySpeed.colors[3] - 0xfd / 255) < 1e-6, 'the fastest is the top of viridis');
  const syn = syntheticFrame(3204, [100, 100, 100], 2);
  assert.equal(syn.particles.length, 3204);
  assert.ok(syn.particles.every((p) => p.r.every((x) => x > 0 && x < 100)));
});

test('schema lookup for the editor\'s hover: by pointer, through arrays, with a summary', async () => {
  const { schemaAt, schemaSummary } = await import('../js/schema.js');
  const S = { type: 'object', properties: {
    mesh: { description: 'grid', type: 'object', required: ['n'], properties: { n: { type: 'array', items: { type: 'integer', minimum: 8, maximum: 1024 }, minItems: 3, maxItems: 3 } } },
    particles: { type: 'object', properties: { species: { type: 'array', items: { type: 'object', properties: { count: { type: 'integer', minimum: 0, description: 'how many' } } } } } },
    time: { type: 'object', properties: { dt: { oneOf: [{ enum: ['auto'] }, { type: 'number', exclusiveMinimum: 0 }], default: 'auto' } } },
  } };
  assert.equal(schemaAt(S, '/mesh').description, 'grid');
  assert.equal(schemaAt(S, '/mesh/n/1').maximum, 1024);
  assert.equal(schemaAt(S, '/particles/species/3/count').description, 'how many');
  assert.equal(schemaAt(S, '/nothing/here'), null);
  assert.equal(schemaSummary(schemaAt(S, '/mesh/n/0')), 'integer; ≥ 8, ≤ 1024');
  assert.equal(schemaSummary(schemaAt(S, '/mesh/n')), 'array of integer; 3 items');
  assert.equal(schemaSummary(schemaAt(S, '/mesh')), 'object; requires n');
  assert.equal(schemaSummary(schemaAt(S, '/time/dt')), '"auto" or number; default "auto"');
});

test('3-D discs: more polygon sides for fewer particles', async () => {
  // view3d.js imports three (no DOM at import time), so node can load it.
  const { discSides } = await import('../js/view3d.js');
  assert.equal(discSides(3204), 12, 'thousands: the cheap 12-gon');
  assert.equal(discSides(288), 24);
  assert.equal(discSides(2), 48, 'a few large spheres get smooth outlines');
});
