import test from 'node:test';
import assert from 'node:assert/strict';
import { plotPanels, xName, SeriesStore } from '../js/plots.js';

const BASE = ['step', 'time', 'kinetic_energy', 'max_divergence', 'vp_x', 'vp_y', 'vp_z', 'wp_x'];

test('panels per mode', () => {
  assert.deepEqual(plotPanels('navier_stokes', BASE).map((p) => [p.id, p.series]),
    [['kinetic_energy', ['kinetic_energy']], ['vp', ['vp_x', 'vp_y', 'vp_z']]]);
  const sh = plotPanels('shear', [...BASE, 'shear_rate_obs', 'stress_xy', 'eta_eff', 'eta_einstein', 'strain']);
  assert.deepEqual(sh.map((p) => p.id), ['kinetic_energy', 'vp', 'eta_eff', 'stress_xy']);
  assert.deepEqual(sh[2].series, ['eta_eff', 'eta_einstein']);
  const el = plotPanels('electrolyte', [...BASE, 'total_ion_charge', 'ion_total_1', 'ion_total_0', 'mobility', 'free_energy_ideal']);
  assert.deepEqual(el.map((p) => p.id), ['kinetic_energy', 'vp', 'mobility', 'ions']);
  assert.deepEqual(el[3].series, ['ion_total_0', 'ion_total_1', 'total_ion_charge']);
  // The names the engine writes today.
  const real = plotPanels('electrolyte', [...BASE, 'mobility_x', 'ion_total_positive', 'ion_total_negative', 'total_ion_charge', 'free_energy_electrostatic']);
  assert.deepEqual(real.find((p) => p.id === 'mobility').series, ['mobility_x']);
  assert.deepEqual(real.find((p) => p.id === 'ions').series, ['ion_total_negative', 'ion_total_positive', 'total_ion_charge']);
  assert.deepEqual(plotPanels('shear', ['step', 'kinetic_energy']).map((p) => p.id), ['kinetic_energy'], 'absent series: no empty panel');
  assert.deepEqual(plotPanels('navier_stokes', []), []);
  // thermal runs: kT_particles (and per species) plotted in every mode when present
  const th = plotPanels('shear', [...BASE, 'kT_particles_1', 'kT_particles', 'kT_particles_0']);
  assert.deepEqual(th.find((p) => p.id === 'kT').series, ['kT_particles', 'kT_particles_0', 'kT_particles_1']);
  assert.equal(plotPanels('navier_stokes', BASE).find((p) => p.id === 'kT'), undefined);
  assert.equal(xName(BASE), 'time');
  assert.equal(xName(['step', 'kinetic_energy']), 'step');
});

test('SeriesStore merges the initial columns with streamed rows, unique by step, in order', () => {
  const s = new SeriesStore();
  s.load({ names: ['step', 'time', 'kinetic_energy'], columns: { step: [0, 10, 20], time: [0, 0.5, 1], kinetic_energy: [0, 1, 2] } });
  s.addRow(30, 1.5, { kinetic_energy: 3, vp_x: 0.1 });
  s.addRow(20, 1, { kinetic_energy: 2.5 });                 // a repeat: the later value wins
  s.addRow(15, 0.75, { kinetic_energy: 1.5 });               // out of order: sorted in
  assert.equal(s.lastStep, 30);
  assert.deepEqual(s.data('time', ['kinetic_energy', 'vp_x']), [[0, 0.5, 0.75, 1, 1.5], [0, 1, 1.5, 2.5, 3], [null, null, null, null, 0.1]]);
  assert.ok(s.names.has('vp_x'));
  // Rows without an x value are dropped (uPlot needs x everywhere).
  s.addRow(40, null, { kinetic_energy: 4 });
  assert.deepEqual(s.data('time', ['kinetic_energy'])[0], [0, 0.5, 0.75, 1, 1.5]);
  assert.equal(s.data('step', ['kinetic_energy'])[0].length, 6);
  // Non-finite values become gaps.
  s.addRow(50, 2.5, { kinetic_energy: 'NaN' });
  assert.equal(s.data('time', ['kinetic_energy'])[1].at(-1), null);
  s.load(null); s.load({ columns: {} });
  assert.equal(s.steps().length, 7);
});

test('SeriesStore thins itself to stay under maxRows, keeping the ends', () => {
  const s = new SeriesStore({ maxRows: 100 });
  for (let k = 0; k <= 1000; k++) s.addRow(k, k / 10, { kinetic_energy: k });
  assert.ok(s.rows.size <= 100);
  assert.equal(s.steps()[0], 0);
  assert.equal(s.lastStep, 1000);
});
