// Copy the pinned uPlot build from node_modules into web/vendor/ (run after
// `npm ci`: `npm run vendor`).  The copies are committed so that the page works
// without any npm install; web/test/vendor.test.mjs checks that they match the
// version the lockfile pins.
import { copyFileSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const pkgDir = join(web, 'node_modules', 'uplot');
const version = JSON.parse(readFileSync(join(pkgDir, 'package.json'), 'utf8')).version;
mkdirSync(join(web, 'vendor'), { recursive: true });
for (const f of ['uPlot.esm.js', 'uPlot.min.css']) {
  copyFileSync(join(pkgDir, 'dist', f), join(web, 'vendor', f));
}
copyFileSync(join(pkgDir, 'LICENSE'), join(web, 'vendor', 'uPlot.LICENSE'));
writeFileSync(join(web, 'vendor', 'VERSIONS'), `uplot ${version}\n`);
console.log(`vendored uplot ${version} into web/vendor/`);
