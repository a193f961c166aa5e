// Make web/node_modules match web/package-lock.json (runs `npm ci` only when
// a pinned package is missing or at another version).  The e2e ctest uses it
// as its setup fixture, so `ctest` works on a fresh checkout; CI may run
// `npm ci` itself beforehand, in which case this does nothing.
import { readFileSync, existsSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { spawnSync } from 'node:child_process';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const lock = JSON.parse(readFileSync(join(web, 'package-lock.json'), 'utf8'));
// Optional packages built for another platform (esbuild's binaries) are never installed.
const otherPlatform = (meta) => meta.optional &&
  ((meta.os && !meta.os.includes(process.platform)) || (meta.cpu && !meta.cpu.includes(process.arch)));
const stale = Object.entries(lock.packages)
  .filter(([path, meta]) => path.startsWith('node_modules/') && !otherPlatform(meta))
  .filter(([path, meta]) => {
    const pj = join(web, path, 'package.json');
    return !existsSync(pj) || JSON.parse(readFileSync(pj, 'utf8')).version !== meta.version;
  })
  .map(([path]) => path.slice('node_modules/'.length));
if (!stale.length) {
  console.log('web/node_modules matches package-lock.json');
  process.exit(0);
}
console.log(`web/node_modules: ${stale.join(', ')} missing or stale; running npm ci`);
const r = spawnSync('npm', ['ci', '--no-audit', '--no-fund'], { cwd: web, stdio: 'inherit' });
process.exit(r.status ?? 1);
