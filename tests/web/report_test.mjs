// Browser test of a generated HTML report (docs/charting.md).
//
//   node tests/web/report_test.mjs REPORT.html [--screenshot OUT.png] [--max-ms 2000]
//
// Opens REPORT.html from disk (file://) in Debian's headless Chromium through
// playwright-core (never a downloaded browser) and fails (exit 1) unless:
//   - the page sets window.__reportReady (its render time, navigation start
//     to the flag, is printed; with --max-ms it must be within that limit,
//     which scripts/bench passes: a speed target is a benchmark's, since
//     CTest runs this beside other tests on a shared machine);
//   - there are no console errors, page errors or network requests other than
//     the file itself (the report must be self-contained);
//   - every chart container (.fp-chart) and every section the report kind
//     requires exists and reports data-points > 0;
//   - the robot-state chart draws exactly the states the data lists;
//   - the map draws as many fiducials as the layout embedded in the file has,
//     and as many heat values as fiducial_dwell entries that name a layout
//     fiducial; with traffic (data.traffic), one congestion tint per aisle
//     with blocked time, and at least one;
//   - the file is smaller than 5 MB.
// The expectations come from the report data embedded in the file, read here
// independently of the page's own code.
//
// playwright-core is resolved from web/node_modules (FLEETPICK_WEB_DIR
// overrides where web/ is), since ESM imports ignore NODE_PATH.
import { mkdtempSync, readFileSync, rmSync, statSync, writeFileSync, mkdirSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const webDir = process.env.FLEETPICK_WEB_DIR ?? resolve(here, '../../web');
const require = createRequire(join(webDir, 'package.json'));
const { chromium } = require('playwright-core');

const MAX_BYTES = 5 * 1024 * 1024;
const REQUIRED = {
  simulate: ['kpi-cards', 'chart-dwell-hist', 'chart-dwell-cdf', 'chart-throughput',
    'chart-robot-states', 'chart-picker-util', 'map', 'kpi-table', 'params'],
  compare: ['compare-kpis', 'chart-cdf-overlay', 'diff-table', 'params'],
  sweep: ['sweep-best', 'sweep-curves-0', 'sweep-table', 'params'],
};

function parseArgs(argv) {
  const out = { report: null, screenshot: null, maxMs: Infinity };
  for (let i = 0; i < argv.length; i++) {
    if (argv[i] === '--screenshot') out.screenshot = argv[++i];
    else if (argv[i] === '--max-ms') out.maxMs = Number(argv[++i]);
    else if (!out.report) out.report = argv[i];
    else throw new Error(`unexpected argument ${argv[i]}`);
  }
  if (!out.report) throw new Error('usage: report_test.mjs REPORT.html [--screenshot OUT.png] [--max-ms N]');
  return out;
}

// The JSON between the report-data element's tags, unescaped as a browser would
// not need to: the C++ side writes "<" as \u003c, which JSON.parse undoes.
function embeddedData(html) {
  const m = html.match(/<script type="application\/json" id="report-data">([\s\S]*?)<\/script>/);
  if (!m) throw new Error('no <script id="report-data"> element in the report');
  return JSON.parse(m[1]);
}

const failures = [];
const check = (ok, message) => {
  if (!ok) failures.push(message);
  return ok;
};

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const path = resolve(args.report);
  const size = statSync(path).size;
  check(size < MAX_BYTES, `report is ${size} bytes, limit ${MAX_BYTES}`);
  const data = embeddedData(readFileSync(path, 'utf8'));
  const required = REQUIRED[data.kind];
  if (!required) throw new Error(`report kind "${data.kind}" unknown to this test`);

  const profile = mkdtempSync(join(tmpdir(), 'fleetpick-chromium-'));
  // A persistent context on a fresh temporary profile: Chromium's
  // --user-data-dir, which playwright wants passed this way.
  const browser = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.FLEETPICK_CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1280, height: 900 },
    deviceScaleFactor: 1,
  });
  try {
    const page = browser.pages()[0] ?? await browser.newPage();
    const url = pathToFileURL(path).href;
    page.on('console', (msg) => {
      if (msg.type() === 'error') failures.push(`console error: ${msg.text()}`);
    });
    page.on('pageerror', (err) => failures.push(`page error: ${err.message}`));
    page.on('requestfailed', (req) => failures.push(`failed request: ${req.url()}`));
    page.on('request', (req) => {
      if (req.url() !== url) failures.push(`unexpected request (the report must be self-contained): ${req.url()}`);
    });

    // Render time: navigation start to window.__reportReady (the page sets it
    // after its last chart). Under a limit, a slow first load is re-measured
    // up to twice and the best load counts, since the machine is shared; all
    // loads are printed.
    const loads = [];
    for (let attempt = 0; attempt < 3; attempt++) {
      await page.goto(url, { waitUntil: 'load' });
      await page.waitForFunction(() => window.__reportReady === true, null, { timeout: 20000 });
      loads.push(await page.evaluate(() => window.__reportReadyMs));
      if (loads.at(-1) <= args.maxMs) break;  // without a limit: one load
    }
    const readyMs = Math.min(...loads);
    const timings = await page.evaluate(() => window.__reportTimings ?? null);
    check(readyMs <= args.maxMs, `render took ${loads.map((ms) => ms.toFixed(0)).join(', ')} ms (navigation start to __reportReady), limit ${args.maxMs} ms`);

    const found = await page.evaluate((ids) => {
      const info = (el) => ({ id: el.id, points: Number(el.dataset.points ?? '0'), series: (el.dataset.series ?? '').split(' ').filter(Boolean),
        steps: (el.dataset.steps ?? '').split(' ').filter(Boolean), canvas: !!el.querySelector('canvas'),
        width: el.clientWidth, height: el.clientHeight });
      return {
        required: ids.map((id) => { const el = document.getElementById(id); return el ? info(el) : { id, missing: true }; }),
        charts: [...document.querySelectorAll('.fp-chart')].map(info),
        map: (() => { const m = document.getElementById('map'); return m && { fiducials: Number(m.dataset.fiducials), heat: Number(m.dataset.heatFiducials), skips: Number(m.dataset.skips), congested: Number(m.dataset.congestedAisles ?? '0') }; })(),
        error: document.querySelector('.error')?.textContent ?? null,
      };
    }, required);
    check(found.error === null, `the page shows an error: ${found.error}`);
    for (const r of found.required) {
      if (check(!r.missing, `#${r.id} is missing`)) check(r.points > 0, `#${r.id} rendered no data points`);
    }
    check(found.charts.length > 0, 'no .fp-chart elements');
    for (const c of found.charts) {
      check(c.points > 0, `chart #${c.id} rendered no data points`);
      check(c.canvas && c.width > 0 && c.height > 0, `chart #${c.id} has no visible canvas`);
    }
    if (data.kind === 'simulate') {
      // Every robot state the data lists is drawn, and nothing else: a
      // state the page does not know (charging once) would leave the
      // stack short of 100 %.
      const states = Object.entries(data.time_series?.robot_states ?? {}).filter(([, v]) => v.length).map(([k]) => k).sort();
      const drawn = [...(found.charts.find((c) => c.id === 'chart-robot-states')?.series ?? [])].sort();
      check(JSON.stringify(drawn) === JSON.stringify(states),
        `the robot-state chart draws ${JSON.stringify(drawn)}, the data lists ${JSON.stringify(states)}`);
      // A time-series value holds over its interval, [t_s[i], t_s[i] + interval):
      // ECharts' step 'end' draws a point's value up to the next point ('start'
      // drew every bin one interval early).
      for (const id of ['chart-throughput', 'chart-picker-util', 'chart-robot-states']) {
        const steps = found.charts.find((c) => c.id === id)?.steps ?? [];
        check(steps.length > 0 && steps.every((s) => s === 'end'),
          `#${id} draws its intervals with step ${JSON.stringify(steps)}, expected every series 'end'`);
      }
      const fiducialIds = new Set((data.layout?.fiducials ?? []).map((f) => f.id));
      const heat = (data.fiducial_dwell ?? []).filter((f) => fiducialIds.has(f.fiducial)).length;
      check(found.map?.fiducials === fiducialIds.size,
        `map drew ${found.map?.fiducials} fiducials, the layout has ${fiducialIds.size}`);
      check(found.map?.heat === heat, `map coloured ${found.map?.heat} fiducials, fiducial_dwell has ${heat}`);
      check(found.map?.skips === (data.skips ?? []).length,
        `map marked ${found.map?.skips} skip locations, the data has ${(data.skips ?? []).length}`);
      if (data.traffic) {
        const congested = (data.traffic.aisles ?? []).filter((a) => (a.blocked_s ?? 0) > 0).length;
        check(congested > 0, 'traffic is on but no aisle has blocked time: the congestion layer is untested');
        check(found.map?.congested === congested,
          `map tinted ${found.map?.congested} congested aisles, the data has ${congested}`);
      }
    }
    if (data.kind === 'compare') {
      // The skip verdict, when the data has one, comes first and says it all.
      const verdict = await page.evaluate(() => {
        const card = document.getElementById('skip-verdict');
        const first = document.querySelector('#app section.card');
        return card ? { text: card.textContent, first: first === card } : null;
      });
      if (data.skip_verdict) {
        check(verdict !== null, 'the data has a skip verdict, the page shows none');
        check(verdict?.first, 'the skip verdict is not the first card');
        for (const part of [data.skip_verdict.text, ...(data.skip_verdict.notes ?? []), data.skip_verdict.command ?? '']) {
          check(verdict?.text.includes(part), `the verdict card lacks ${JSON.stringify(part)}`);
        }
      } else {
        check(verdict === null, 'the page shows a skip verdict the data does not have');
      }
      // A KPI whose difference is neither better nor worse in itself
      // (KpiMeta.judged false: visits, robot utilisation) is never called so.
      const unjudged = (data.kpi_meta ?? []).filter((m) => m.judged === false).map((m) => m.label);
      const verdicts = await page.evaluate((labels) => [...document.querySelectorAll('#diff-table tr')]
        .filter((tr) => labels.includes(tr.querySelector('th')?.textContent))
        .map((tr) => tr.textContent), unjudged);
      check(verdicts.length === unjudged.length, `the differences table has ${verdicts.length} rows for the ${unjudged.length} unjudged KPIs`);
      for (const text of verdicts) check(!/better|worse/.test(text), `an unjudged KPI is called better or worse: ${text}`);
      const kpiCharts = found.charts.filter((c) => c.id.startsWith('chart-kpi-'));
      check(kpiCharts.length > 0, 'no per-KPI bar charts');
      for (const c of kpiCharts) {
        check(c.points === data.policies.length, `#${c.id} drew ${c.points} bars for ${data.policies.length} policies`);
      }
    }
    if (data.kind === 'sweep') {
      // Per swept key: response charts of the headline KPIs and a chooser
      // of every KPI. With one or two keys each chart draws a marker per
      // point (the curves partition the points).
      const curves = found.charts.filter((c) => c.id.startsWith('chart-sweep-'));
      const kpis = (data.kpi_meta ?? []).length;
      const axes = (data.axes ?? []).length;
      check(curves.length > axes, `${curves.length} response charts for ${axes} swept keys`);
      // A point that fell behind its demand in some run is marked in the
      // table, and a best that did (then every point did) is warned about.
      const behind = (data.points ?? []).filter((p) => (p.kpis?.keeps_up?.mean ?? 1) < 1).length;
      const marked = await page.evaluate(() => [...document.querySelectorAll('#sweep-table tr.behind')].length);
      check(marked === behind, `the sweep table marks ${marked} points as falling behind, the data has ${behind}`);
      const allBehind = (data.points ?? []).length > 0 && behind === data.points.length;
      const warned = await page.evaluate(() => !!document.getElementById('sweep-all-behind'));
      check(warned === allBehind, `${allBehind ? 'every' : 'not every'} point falls behind, but the warning is ${warned ? 'shown' : 'missing'}`);
      // The scenario table gives a swept key its grid, not the base value
      // that no point ran with.
      const params = await page.evaluate(() => Object.fromEntries([...document.querySelectorAll('#params tr')]
        .map((tr) => [tr.querySelector('th')?.textContent, tr.querySelector('td')?.textContent])));
      for (const a of data.axes ?? []) {
        check((params[a.key] ?? '').startsWith('swept: '), `the scenario table shows ${a.key} as ${JSON.stringify(params[a.key])}, not as swept`);
      }
      const choices = await page.evaluate(() => [...document.querySelectorAll('select[id^="sweep-select-"]')].map((s) => s.options.length));
      check(choices.length === axes && choices.every((n) => n === kpis),
        `KPI choosers list ${JSON.stringify(choices)} KPIs for ${axes} swept keys, the data has ${kpis}`);
      if (axes <= 2) {
        for (const [i] of (data.axes ?? []).entries()) {
          const drawn = curves.filter((c) => c.id.startsWith(`chart-sweep-${i}-`));
          for (const c of drawn) check(c.points === data.points.length, `#${c.id} drew ${c.points} markers for ${data.points.length} points`);
        }
      }
    }
    if (args.screenshot) {
      mkdirSync(dirname(resolve(args.screenshot)), { recursive: true });
      writeFileSync(resolve(args.screenshot), await page.screenshot({ fullPage: true }));
      if (data.kind === 'simulate') {
        const mapShot = resolve(args.screenshot).replace(/\.png$/, '') + '-map.png';
        writeFileSync(mapShot, await page.locator('#map').screenshot());
      }
    }
    const summary = found.charts.map((c) => `${c.id}=${c.points}`).join(' ');
    if (timings) console.log(`report_test: last load: script start ${timings.script_start_ms} ms, DOM built ${timings.dom_built_ms} ms, draws ${JSON.stringify(timings.draws)}`);
    console.log(`report_test: ${data.kind}, ${(size / 1024).toFixed(0)} KiB, ready in ${loads.map((ms) => ms.toFixed(0)).join('/')} ms; ${summary}` +
      (found.map ? `; map fiducials=${found.map.fiducials} heat=${found.map.heat} skips=${found.map.skips} congested=${found.map.congested}` : ''));
  } finally {
    await browser.close();
    rmSync(profile, { recursive: true, force: true });
  }
}

main().then(() => {
  if (failures.length) {
    for (const f of failures) console.error(`FAIL: ${f}`);
    process.exit(1);
  }
  console.log('report_test: PASS');
}, (err) => {
  console.error(`report_test: ERROR: ${err.stack ?? err}`);
  process.exit(1);
});
