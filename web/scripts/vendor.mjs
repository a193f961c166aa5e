// Refresh web/vendor/ from node_modules (run after `npm ci`: `npm run vendor`).
// The results are committed so that the page needs no npm install and no build
// step; web/test/vendor.test.mjs checks that they name the versions the
// lockfile pins.
//
//   uPlot.esm.js, uPlot.min.css   copied from uplot/dist
//   three.esm.js                  esbuild bundle of scripts/vendor-src/three.mjs
//                                 (three + OrbitControls), minified
//   codemirror.esm.js             esbuild bundle of scripts/vendor-src/codemirror.mjs
//                                 (CodeMirror 6, lang-json, codemirror-json-schema;
//                                 its markdown helper replaced by vendor-src/markdown.mjs,
//                                 style-mod patched to use adoptedStyleSheets: see
//                                 styleModPatch), minified
// The bundles are reproducible: the same lockfile gives the same bytes.
import { copyFileSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { build } from 'esbuild';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const vendor = join(web, 'vendor');
const src = join(web, 'scripts', 'vendor-src');
const version = (name) => JSON.parse(readFileSync(join(web, 'node_modules', name, 'package.json'), 'utf8')).version;
mkdirSync(vendor, { recursive: true });

const uplot = join(web, 'node_modules', 'uplot');
for (const f of ['uPlot.esm.js', 'uPlot.min.css']) copyFileSync(join(uplot, 'dist', f), join(vendor, f));
copyFileSync(join(uplot, 'LICENSE'), join(vendor, 'uPlot.LICENSE'));

/** codemirror-json-schema's utils/markdown.js -> our shiki-free stand-in. */
const markdownStub = {
  name: 'markdown-stub',
  setup(b) {
    b.onResolve({ filter: /utils\/markdown(\.js)?$/ }, (a) =>
      a.importer.includes('codemirror-json-schema') ? { path: join(src, 'markdown.mjs') } : undefined);
  },
};

/**
 * style-mod (CodeMirror's CSS-in-JS) writes a <style> element into a document,
 * which the page's CSP (no inline style) blocks; in a shadow root it uses a
 * constructable stylesheet instead.  The patch takes that path for documents
 * too (document.adoptedStyleSheets: Chromium 73+, Firefox 101+, Safari 16.4+).
 */
const styleModPatch = {
  name: 'style-mod-adopted-sheets',
  setup(b) {
    b.onLoad({ filter: /style-mod[\\/]src[\\/]style-mod\.js$/ }, async (a) => {
      const { readFile } = await import('node:fs/promises');
      const text = await readFile(a.path, 'utf8');
      const from = 'if (!root.head && root.adoptedStyleSheets && win.CSSStyleSheet) {';
      if (!text.includes(from)) throw new Error('style-mod changed: re-check the adoptedStyleSheets patch');
      return { contents: text.replace(from, 'if (root.adoptedStyleSheets && win.CSSStyleSheet) {'), loader: 'js' };
    });
  },
};

const bundles = {
  'three.esm.js': { entry: 'three.mjs', pkgs: ['three'] },
  'codemirror.esm.js': {
    entry: 'codemirror.mjs',
    pkgs: ['@codemirror/state', '@codemirror/view', '@codemirror/commands', '@codemirror/language',
      '@codemirror/autocomplete', '@codemirror/lint', '@codemirror/lang-json', 'codemirror-json-schema', 'markdown-it'],
  },
};
const lines = [`uplot ${version('uplot')}`];
for (const [out, b] of Object.entries(bundles)) {
  const names = b.pkgs.map((p) => `${p} ${version(p)}`);
  lines.push(...names);
  await build({
    entryPoints: [join(src, b.entry)], bundle: true, format: 'esm', minify: true, target: 'es2022',
    legalComments: 'eof', outfile: join(vendor, out), plugins: [markdownStub, styleModPatch], logLevel: 'warning',
    banner: { js: `/* ${out}: esbuild bundle (web/scripts/vendor.mjs) of ${names.join(', ')}; MIT licences at the end */` },
  });
}
writeFileSync(join(vendor, 'VERSIONS'), lines.join('\n') + '\n');
console.log(`vendored into web/vendor/:\n  ${lines.join('\n  ')}`);
