import test from 'node:test';
import assert from 'node:assert/strict';
import { parseCsv, msdPanel, vacfPanel, analysisNote } from '../js/trajectory.js';

const MSD = 'lag,lag_time,msd_x,msd_y,msd_z,msd,samples\n' +
  '0,0,0,0,0,0,30\n1,0.5,1,2,3,6,28\n2,1,2,4,6,12,26\n3,1.5,3,6,9,18,24\n';
const VACF = 'lag,lag_time,vacf,vacf_normalised,wacf,wacf_normalised,samples\n' +
  '0,0,4,1,2,1,30\n1,0.5,2,0.5,1,0.5,28\n';

test('parseCsv reads the header and numeric columns', () => {
  const t = parseCsv(MSD);
  assert.deepEqual(t.names, ['lag', 'lag_time', 'msd_x', 'msd_y', 'msd_z', 'msd', 'samples']);
  assert.equal(t.rows, 4);
  assert.deepEqual(t.cols.msd, [0, 6, 12, 18]);
  assert.deepEqual(parseCsv(''), { names: [], cols: {}, rows: 0 });
});

test('msdPanel drops lag 0 (log axes) and adds the fit over its window only', () => {
  const a = { msd_fit: { D: 2, D_x: 1, D_y: 2, D_z: 3, c_x: 0, c_y: 0, c_z: 0, from: 0.9, to: 1.6 } };
  const p = msdPanel(parseCsv(MSD), a);
  assert.deepEqual(p.data[0], [0.5, 1, 1.5]);
  assert.deepEqual(p.data[1], [6, 12, 18]);
  assert.deepEqual(p.series, ['msd', 'msd_x', 'msd_y', 'msd_z', 'msd_fit']);
  // 2 (1 + 2 + 3) t inside [0.9, 1.6], null outside
  assert.deepEqual(p.data[5], [null, 12, 18]);
  assert.match(p.labels[4], /D = 2 dx²\/τ/);
  const bare = msdPanel(parseCsv(MSD), null);
  assert.equal(bare.data.length, 5);
  // an axis that does not move: no points on the log axis
  const still = msdPanel(parseCsv(MSD.replace(/\n(\d),([\d.]+),(\d+),/g, '\n$1,$2,0,')), null);
  assert.deepEqual(still.data[2], [null, null, null]);
});

test('vacfPanel: normalised translational and rotational series against lag time', () => {
  const p = vacfPanel(parseCsv(VACF));
  assert.deepEqual(p.data, [[0, 0.5], [1, 0.5], [1, 0.5]]);
  assert.deepEqual(p.labels, ['velocity', 'angular velocity']);
});

test('analysisNote states the frames, D and the window', () => {
  const n = analysisNote({ frames: 31, frames_used: 31, frame_interval_steps: 10, frame_interval: 0.6, particles: 2,
    msd_fit: { D: 1.5e-5, from: 1.8, to: 9, points: 12, window_rule: '10 % to 50 % of the frames\' span' } });
  assert.match(n, /31 of 31 particle frames, every 10 steps/);
  assert.match(n, /D = 1\.500e-5 dx²\/τ/);
  assert.match(n, /1\.8–9 τ \(12 lags/);
  assert.match(analysisNote({ frames: 2, frames_used: 2, frame_interval_steps: 5, frame_interval: 1, particles: 1, msd_fit: {} }), /no diffusion fit/);
});
