import test from 'node:test';
import assert from 'node:assert/strict';
import { Client, AuthError, HttpError, query, normaliseParticles, normaliseFiles } from '../js/api.js';

function fakeFetch(routes) {
  const calls = [];
  const f = async (url, init) => {
    calls.push({ url, init });
    const r = routes(url, init) || { status: 404, body: '' };
    const headers = new Map(Object.entries(r.headers || {}).map(([k, v]) => [k.toLowerCase(), v]));
    return {
      status: r.status, ok: r.status >= 200 && r.status < 300,
      headers: { get: (n) => headers.get(n.toLowerCase()) ?? null },
      text: async () => (typeof r.body === 'string' ? r.body : JSON.stringify(r.body)),
      json: async () => (typeof r.body === 'string' ? JSON.parse(r.body) : r.body),
    };
  };
  return { f, calls };
}

test('query strings skip empty values and join arrays', () => {
  assert.equal(query({ state: 'running', limit: 50, cursor: null, x: '' }), '?state=running&limit=50');
  assert.equal(query({ names: ['a', 'b'], since_step: 0 }), '?names=a%2Cb&since_step=0');
  assert.equal(query({}), '');
});

test('login sends the bearer header once, never in the URL; later calls rely on the cookie', async () => {
  const { f, calls } = fakeFetch((url, init) => {
    if (url === '/api/v1/session') return init.headers.Authorization === 'Bearer s3cret' ? { status: 204 } : { status: 401 };
    if (url.startsWith('/api/v1/jobs')) return { status: 200, headers: { 'Content-Type': 'application/json' }, body: { items: [], next_cursor: null } };
  });
  const c = new Client({ fetch: f });
  assert.equal(await c.login('  s3cret\n'), true);
  await c.listJobs({ state: 'running' });
  assert.equal(calls[0].init.method, 'POST');
  assert.ok(!calls.some((k) => k.url.includes('s3cret')));
  assert.equal(calls[1].init.headers.Authorization, undefined);
  assert.equal(calls[1].init.credentials, 'same-origin');
  assert.equal(calls[1].url, '/api/v1/jobs?state=running&limit=100');
  await assert.rejects(c.login('wrong'), AuthError);
});

test('401 calls onAuthRequired; problem documents become HttpError with the errors', async () => {
  let asked = 0;
  const problem = { type: 'https://spflow.invalid/problems/validation', title: 'Job specification is invalid', status: 422, detail: '1 field failed validation', errors: [{ pointer: '/steps', detail: 'must be >= 1' }] };
  const { f, calls } = fakeFetch((url) => {
    if (url.startsWith('/api/v1/jobs?dry_run=1')) return { status: 422, headers: { 'Content-Type': 'application/problem+json' }, body: problem };
    if (url === '/api/v1/info') return { status: 401, body: '' };
    if (url === '/api/v1/jobs/x/log?tail=5') return { status: 200, headers: { 'Content-Type': 'text/plain' }, body: 'a\nb\n' };
  });
  const c = new Client({ fetch: f, onAuthRequired: () => asked++ });
  await assert.rejects(c.info(), AuthError);
  assert.equal(asked, 1);
  const e = await c.submit('{"steps": 0}', { dryRun: true }).catch((x) => x);
  assert.ok(e instanceof HttpError);
  assert.equal(e.status, 422);
  assert.deepEqual(e.problem.errors, problem.errors);
  assert.equal(e.message, '1 field failed validation');
  const sent = calls.find((k) => k.url.includes('dry_run'));
  assert.equal(sent.init.body, '{"steps": 0}', 'the text is sent as typed');
  assert.equal(sent.init.headers['Content-Type'], 'application/json');
  assert.equal(await c.log('x', 5), 'a\nb\n');
  // A real submit carries the Idempotency-Key; a dry run does not need one.
  await c.submit('{}', { idempotencyKey: 'k1' }).catch(() => {});
  assert.equal(calls.at(-1).url, '/api/v1/jobs');
  assert.equal(calls.at(-1).init.headers['Idempotency-Key'], 'k1');
  await c.submit('{}', { dryRun: true, idempotencyKey: 'k2' }).catch(() => {});
  assert.equal(calls.at(-1).init.headers['Idempotency-Key'], undefined);
});

test('allJobs follows the cursor', async () => {
  const { f } = fakeFetch((url) => {
    const cur = new URL(url, 'http://x').searchParams.get('cursor');
    return { status: 200, headers: { 'Content-Type': 'application/json' }, body: cur ? { items: [{ id: 'b' }], next_cursor: null } : { items: [{ id: 'a' }], next_cursor: 'c1' } };
  });
  assert.deepEqual((await new Client({ fetch: f }).allJobs()).map((j) => j.id), ['a', 'b']);
});

test('normalising the particles and files answers', () => {
  assert.deepEqual(normaliseParticles({ step: 5, time: 1, n: 2, position: [[1, 2, 3], [4, 5, 6]], radius: [4, 3] }).particles,
    [{ r: [1, 2, 3], radius: 4, species: 0 }, { r: [4, 5, 6], radius: 3, species: 0 }]);
  assert.deepEqual(normaliseParticles({ step: 5, position: [[1, 2, 3]], radius: 2, species: [1] }).particles, [{ r: [1, 2, 3], radius: 2, species: 1 }]);
  const arr = { step: 1, time: 0, box: [8, 8, 8], particles: [{ r: [0, 0, 0], radius: 1, species: 0 }] };
  assert.deepEqual(normaliseParticles(arr), arr);
  assert.deepEqual(normaliseParticles(null).particles, []);
  assert.deepEqual(normaliseParticles({ step: 4, position: [], radius: [], steps: [0, 2, 4] }).steps, [0, 2, 4], 'the frames\' steps');
  assert.deepEqual(normaliseFiles({ items: [{ name: 'a' }] }), [{ name: 'a' }]);
  assert.deepEqual(normaliseFiles([{ name: 'b' }]), [{ name: 'b' }]);
  assert.deepEqual(normaliseFiles(null), []);
  assert.equal(new Client({ fetch: () => {} }).fileUrl('J', 'vtk/snap 1.vti'), '/api/v1/jobs/J/files/vtk/snap%201.vti');
});

test('archive: URL with the chosen names; detected by HEAD (404 = absent, 405 = GET-only route)', async () => {
  const c = new Client({ fetch: async () => ({ status: 404, ok: false }) });
  assert.equal(c.archiveUrl('J1'), '/api/v1/jobs/J1/archive');
  assert.equal(c.archiveUrl('J1', ['result.h5', 'vtk/a.vti']), '/api/v1/jobs/J1/archive?names=result.h5%2Cvtk%2Fa.vti');
  assert.equal(await c.hasArchive('J1'), false);
  for (const [status, want] of [[200, true], [405, true], [404, false]]) {
    const k = new Client({ fetch: async (url, init) => { assert.equal(init.method, 'HEAD'); return { status, ok: status < 300 }; } });
    assert.equal(await k.hasArchive('J1'), want, `HEAD ${status}`);
  }
  const broken = new Client({ fetch: async () => { throw new Error('network'); } });
  assert.equal(await broken.hasArchive('J1'), false);
});
