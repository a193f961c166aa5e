// The committed files in web/vendor/ are those of the versions the lockfile
// pins (so the page works without npm install, and stays in step): uPlot
// copied, three.js and CodeMirror bundled by scripts/vendor.mjs.
import test from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, existsSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createHash } from 'node:crypto';

const WEB = join(dirname(fileURLToPath(import.meta.url)), '..');
const lock = JSON.parse(readFileSync(join(WEB, 'package-lock.json'), 'utf8'));
const pkg = JSON.parse(readFileSync(join(WEB, 'package.json'), 'utf8'));
const pinned = (name) => lock.packages[`node_modules/${name}`].version;

test('dependencies are pinned exactly, and the lockfile agrees', () => {
  for (const deps of [pkg.dependencies, pkg.devDependencies]) {
    for (const [name, v] of Object.entries(deps)) {
      assert.match(v, /^\d+\.\d+\.\d+$/, `${name} is pinned to an exact version`);
      assert.equal(pinned(name), v, `${name} lockfile version`);
    }
  }
  assert.deepEqual(Object.keys(pkg.devDependencies).sort(), ['esbuild', 'playwright-core']);
  for (const name of ['uplot', 'three', 'codemirror-json-schema', '@codemirror/view', '@codemirror/lang-json']) {
    assert.ok(pkg.dependencies[name], `${name} is a dependency`);
  }
});

test('vendor/VERSIONS names the pinned version of every vendored package', () => {
  const lines = readFileSync(join(WEB, 'vendor', 'VERSIONS'), 'utf8').trim().split('\n');
  assert.ok(lines.length >= 3);
  for (const l of lines) {
    const [name, v] = l.split(' ');
    assert.equal(v, pinned(name), `${name} in VERSIONS is the locked version`);
  }
  for (const name of ['uplot', 'three', 'codemirror-json-schema', '@codemirror/view', '@codemirror/state']) {
    assert.ok(lines.some((l) => l.startsWith(name + ' ')), `${name} listed`);
  }
});

test('vendored uPlot is the pinned version', () => {
  const esm = readFileSync(join(WEB, 'vendor', 'uPlot.esm.js'), 'utf8');
  assert.ok(esm.includes(`(v${pinned('uplot')})`), `vendor/uPlot.esm.js banner names v${pinned('uplot')}`);
  assert.ok(existsSync(join(WEB, 'vendor', 'uPlot.min.css')));
  assert.ok(existsSync(join(WEB, 'vendor', 'uPlot.LICENSE')));
  // With node_modules installed (npm ci), the copies are byte-identical.
  const nm = join(WEB, 'node_modules', 'uplot', 'dist');
  if (existsSync(nm)) {
    const sha = (p) => createHash('sha256').update(readFileSync(p)).digest('hex');
    for (const f of ['uPlot.esm.js', 'uPlot.min.css']) assert.equal(sha(join(WEB, 'vendor', f)), sha(join(nm, f)), f);
  }
});

test('the bundles name their packages and versions, and keep the licences', async () => {
  const three = readFileSync(join(WEB, 'vendor', 'three.esm.js'), 'utf8');
  assert.ok(three.startsWith(`/* three.esm.js: esbuild bundle (web/scripts/vendor.mjs) of three ${pinned('three')}`));
  assert.match(three, /Copyright 2010-\d+ Three\.js Authors/);
  const cm = readFileSync(join(WEB, 'vendor', 'codemirror.esm.js'), 'utf8');
  assert.ok(cm.includes(`codemirror-json-schema ${pinned('codemirror-json-schema')}`));
  assert.ok(cm.includes(`@codemirror/view ${pinned('@codemirror/view')}`));
  // The style-mod patch: CodeMirror's CSS goes into a constructable sheet, not a <style> the CSP blocks.
  assert.ok(!/if\(!\w+\.head&&\w+\.adoptedStyleSheets/.test(cm), 'style-mod patched to adopt sheets in documents');
  // Both load as ES modules and export what the page imports.
  const t = await import(join(WEB, 'vendor', 'three.esm.js'));
  for (const name of ['WebGLRenderer', 'InstancedMesh', 'OrbitControls', 'EdgesGeometry']) assert.equal(typeof t[name], 'function', name);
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
