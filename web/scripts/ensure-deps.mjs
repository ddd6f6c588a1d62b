// Runs `npm ci` in web/ unless node_modules already holds exactly what
// package-lock.json pins (npm's own node_modules/.package-lock.json says what
// is installed). Several build directories share web/node_modules, so each
// would otherwise reinstall it from scratch.
//
//   node scripts/ensure-deps.mjs STAMP
import { execFileSync } from 'node:child_process';
import { existsSync, readFileSync, writeFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const stamp = process.argv[2];

function installedMatchesLock() {
  const hidden = join(web, 'node_modules/.package-lock.json');
  if (!existsSync(hidden)) return false;
  const want = JSON.parse(readFileSync(join(web, 'package-lock.json'), 'utf8')).packages ?? {};
  const have = JSON.parse(readFileSync(hidden, 'utf8')).packages ?? {};
  for (const [path, meta] of Object.entries(want)) {
    if (path === '' || meta.optional && !have[path]) continue;
    if (!have[path] || have[path].version !== meta.version) return false;
    if (!existsSync(join(web, path))) return false;
  }
  return true;
}

if (installedMatchesLock()) {
  console.log('web: node_modules matches package-lock.json');
} else {
  // --ignore-scripts: nothing we use needs an install script (esbuild finds
  // its platform binary in the optional @esbuild/* package), and it keeps
  // the install to registry tarballs only.
  const npm = process.platform === 'win32' ? 'npm.cmd' : 'npm';
  execFileSync(npm, ['ci', '--ignore-scripts', '--no-audit', '--no-fund'], { cwd: web, stdio: 'inherit' });
}
if (stamp) writeFileSync(stamp, 'ok\n');
