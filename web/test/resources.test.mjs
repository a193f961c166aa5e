import test from 'node:test';
import assert from 'node:assert/strict';
import { readResources, applyResources, resourcesText, whereText } from '../js/resources.js';

const SPEC = '{"mode": "navier_stokes", "mesh": {"n": [16, 16, 16]}, "steps": 10}';

test('the form reads what the spec says, empty for what it leaves out', () => {
  assert.deepEqual(readResources(SPEC), { backend: '', ranks: '', threads: '', nodes: '', walltime: '', partition: '' });
  const t = '{"steps": 1, "resources": {"backend": "slurm", "ranks": 2, "partition": "debug"}}';
  assert.deepEqual(readResources(t), { backend: 'slurm', ranks: '2', threads: '', nodes: '', walltime: '', partition: 'debug' });
  assert.equal(readResources('{"steps": '), null);
  assert.equal(readResources('[1]'), null);
});

test('the form writes resources into the spec; empty fields are the daemon defaults', () => {
  const out = JSON.parse(applyResources(SPEC, { backend: 'slurm', ranks: '2', threads: ' 4 ', walltime: '600', partition: '' }));
  assert.deepEqual(out.resources, { backend: 'slurm', ranks: 2, threads: 4, walltime: 600 });
  assert.deepEqual(out.mesh, { n: [16, 16, 16] });
  // a value that is no integer is kept as typed: the daemon names /resources/ranks
  assert.equal(JSON.parse(applyResources(SPEC, { ranks: '2.5' })).resources.ranks, '2.5');
  // nothing set: no resources object at all
  const withRes = applyResources(SPEC, { ranks: '2' });
  assert.equal('resources' in JSON.parse(applyResources(withRes, { ranks: '' })), false);
  assert.equal(applyResources('{"steps": ', { ranks: '2' }), null);
});

test('summaries of where a job runs', () => {
  const job = { backend: 'slurm', scheduler_id: 42, state: 'queued', reason: 'Resources',
    spec: { resources: { backend: 'slurm', ranks: 2, threads: 4, walltime: 600, partition: 'debug' } } };
  assert.equal(resourcesText(job), 'slurm · 2 ranks × 4 threads · walltime 600 s · partition debug');
  assert.equal(whereText(job), 'slurm #42 · Resources');
  assert.equal(whereText({ ...job, state: 'running' }), 'slurm #42');
  assert.equal(whereText({ backend: 'local', state: 'running' }), '');
  assert.equal(resourcesText({ backend: 'local', spec: {} }), 'local · 1 rank × default threads');
});

test('state events carry the scheduler reason while queued', async () => {
  const { applyEvent } = await import('../js/sse.js');
  let j = applyEvent({ id: 'a', state: 'queued' }, { type: 'state', payload: { state: 'queued', reason: 'Priority' } });
  assert.equal(j.reason, 'Priority');
  j = applyEvent(j, { type: 'state', payload: { state: 'running', error: null } });
  assert.equal(j.reason, null);
});
