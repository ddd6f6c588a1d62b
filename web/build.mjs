// Builds the report page: bundles src/main.js (ECharts included) into one
// minified IIFE, inlines it and the CSS into src/template.html and writes
// <outdir>/report.html. The page still holds the two markers the C++ side
// fills in (docs/charting.md): @@FLEETPICK_TITLE@@ and @@FLEETPICK_REPORT_DATA@@.
//
//   node build.mjs [--outdir DIR]      (default: dist)
import { build } from 'esbuild';
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const outdir = resolve(args.includes('--outdir') ? args[args.indexOf('--outdir') + 1] : join(here, 'dist'));
mkdirSync(outdir, { recursive: true });

const result = await build({
  entryPoints: [join(here, 'src/main.js')],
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

function fail(message) {
  console.error(`web/build.mjs: ${message}`);
  process.exit(1);
}
// The bundle sits inside <script>...</script>: a literal "</script" in it
// would end the element early.
if (/<\/script/i.test(js)) fail('the bundle contains "</script"; cannot inline it');
if (/<\/style/i.test(css)) fail('the CSS contains "</style"; cannot inline it');
for (const marker of ['@@FLEETPICK_TITLE@@', '@@FLEETPICK_REPORT_DATA@@']) {
  if (js.includes(marker) || css.includes(marker)) fail(`the bundle contains the marker ${marker}`);
}

const template = readFileSync(join(here, 'src/template.html'), 'utf8');
// Function replacers: "$" sequences in the bundle must stay literal.
const page = template.replace('@@FLEETPICK_CSS@@', () => css.trim()).replace('@@FLEETPICK_JS@@', () => js.trim());
for (const marker of ['@@FLEETPICK_TITLE@@', '@@FLEETPICK_REPORT_DATA@@']) {
  if (page.split(marker).length !== 2) fail(`the template must hold ${marker} exactly once`);
}
writeFileSync(join(outdir, 'report.html'), page);
console.log(`web/build.mjs: ${join(outdir, 'report.html')} (${(page.length / 1024).toFixed(0)} KiB; js ${(js.length / 1024).toFixed(0)} KiB)`);
