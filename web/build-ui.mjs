// Builds the screens of `fleetpick serve` (docs/ui.md): bundles
// src/live/dashboard.js and src/live/picker.js (the dashboard includes the
// report's map renderer and ECharts) into minified IIFEs and inlines each,
// with its CSS, into src/live/page.html. Writes <outdir>/dashboard.html and
// <outdir>/picker.html; the server embeds them (scripts/embed-ui-cpp.mjs).
//
//   node build-ui.mjs [--outdir DIR]      (default: dist)
import { build } from 'esbuild';
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const outdir = resolve(args.includes('--outdir') ? args[args.indexOf('--outdir') + 1] : join(here, 'dist'));
mkdirSync(outdir, { recursive: true });

function fail(message) {
  console.error(`web/build-ui.mjs: ${message}`);
  process.exit(1);
}

const template = readFileSync(join(here, 'src/live/page.html'), 'utf8');
const titles = { dashboard: 'fleetpick — live site', picker: 'fleetpick — picker' };
for (const name of ['dashboard', 'picker']) {
  const result = await build({
    entryPoints: [join(here, `src/live/${name}.js`)],
    bundle: true,
    minify: true,
    format: 'iife',
    target: ['chrome100', 'firefox100', 'safari15'],
    legalComments: 'none',
    charset: 'utf8',
    write: false,
    outdir,
    logLevel: 'warning',
  });
  const js = result.outputFiles.find((f) => f.path.endsWith('.js')).text;
  const css = result.outputFiles.find((f) => f.path.endsWith('.css'))?.text ?? '';
  if (/<\/script/i.test(js)) fail(`${name}: the bundle contains "</script"; cannot inline it`);
  if (/<\/style/i.test(css)) fail(`${name}: the CSS contains "</style"; cannot inline it`);
  const page = template.replace('@@TITLE@@', () => titles[name])
    .replace('@@CLASS@@', () => name)
    .replace('@@CSS@@', () => css.trim())
    .replace('@@JS@@', () => js.trim());
  writeFileSync(join(outdir, `${name}.html`), page);
  console.log(`web/build-ui.mjs: ${join(outdir, `${name}.html`)} (${(page.length / 1024).toFixed(0)} KiB)`);
}
