// The committed copies in web/vendor/ are the files of the uPlot version the
// lockfile pins (so the page works without npm install, and stays in step).
import test from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, existsSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createHash } from 'node:crypto';

const WEB = join(dirname(fileURLToPath(import.meta.url)), '..');
const lock = JSON.parse(readFileSync(join(WEB, 'package-lock.json'), 'utf8'));
const pkg = JSON.parse(readFileSync(join(WEB, 'package.json'), 'utf8'));
const pinned = lock.packages['node_modules/uplot'].version;

test('dependencies are pinned exactly, and the lockfile agrees', () => {
  for (const deps of [pkg.dependencies, pkg.devDependencies]) {
    for (const [name, v] of Object.entries(deps)) {
      assert.match(v, /^\d+\.\d+\.\d+$/, `${name} is pinned to an exact version`);
      assert.equal(lock.packages[`node_modules/${name}`].version, v, `${name} lockfile version`);
    }
  }
  assert.deepEqual(Object.keys(pkg.dependencies), ['uplot']);
  assert.deepEqual(Object.keys(pkg.devDependencies), ['playwright-core']);
});

test('vendored uPlot is the pinned version', () => {
  const esm = readFileSync(join(WEB, 'vendor', 'uPlot.esm.js'), 'utf8');
  assert.ok(esm.includes(`(v${pinned})`), `vendor/uPlot.esm.js banner names v${pinned}`);
  assert.equal(readFileSync(join(WEB, 'vendor', 'VERSIONS'), 'utf8').trim(), `uplot ${pinned}`);
  assert.ok(existsSync(join(WEB, 'vendor', 'uPlot.min.css')));
  assert.ok(existsSync(join(WEB, 'vendor', 'uPlot.LICENSE')));
  // With node_modules installed (npm ci), the copies are byte-identical.
  const nm = join(WEB, 'node_modules', 'uplot', 'dist');
  if (existsSync(nm)) {
    const sha = (p) => createHash('sha256').update(readFileSync(p)).digest('hex');
    for (const f of ['uPlot.esm.js', 'uPlot.min.css']) assert.equal(sha(join(WEB, 'vendor', f)), sha(join(nm, f)), f);
  }
});

test('the page has no inline script or style (it runs under CSP default-src \'self\')', () => {
  const html = readFileSync(join(WEB, 'index.html'), 'utf8');
  assert.ok(!/<script(?![^>]*\bsrc=)[^>]*>/i.test(html), 'no inline <script>');
  assert.ok(!/<style/i.test(html), 'no <style>');
  assert.ok(!/\sstyle=/i.test(html), 'no style= attributes');
  assert.ok(!/\son[a-z]+=/i.test(html), 'no inline event handlers');
  for (const m of html.matchAll(/(?:src|href)="(\/ui\/[^"]+)"/g)) {
    assert.ok(existsSync(join(WEB, m[1].slice(4))), `${m[1]} exists in web/`);
  }
});
