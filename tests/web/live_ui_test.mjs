// Browser test of the live screens (docs/ui.md) against the real server.
//
//   node tests/web/live_ui_test.mjs --fleetpick BIN --artifacts DIR [--skip-fleet | --fleet-only]
//
// Starts `fleetpick serve` itself (port 0; it waits for the "listening on"
// line) and drives Debian's headless Chromium through playwright-core
// (never a downloaded browser), with two servers:
//
//   A. the default site, simulated robots, --pickers people, --orders api,
//      a fast --speed. A picker signs in on a 390x844 viewport and logs in;
//      an order is submitted through the API; the picker gets its tasks and
//      confirms them by typing the barcodes (one wrong scan is refused with
//      the server's message, one line is reported short); the dashboard, in
//      a second page, shows the robot leave the face, the KPI tiles change,
//      the order appear in the order list and complete (packed, one line
//      short). The supervisor changes max dwell (applied), pauses a robot
//      (the screen and the server say paused) and resumes it.
//   B. 1,000 simulated robots (--set robots.count=1000): the dashboard's
//      frame rate (requestAnimationFrame, printed) and the event stream's
//      bytes per second (printed), and a screenshot.
//
// Everywhere: no console errors, no page errors, no failed requests; every
// chart and the map have data; axe-core finds no serious or critical
// violation on either page. Screenshots go to DIR. Every wait is on a
// condition with a deadline (the machine running it may be loaded), never a
// fixed sleep.
//
// playwright-core and axe-core are resolved from web/node_modules
// (FLEETPICK_WEB_DIR overrides where web/ is).
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

import { startServe, stopServe } from './serve_process.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const webDir = process.env.FLEETPICK_WEB_DIR ?? resolve(here, '../../web');
const require = createRequire(join(webDir, 'package.json'));
const { chromium } = require('playwright-core');
const AXE = readFileSync(require.resolve('axe-core/axe.min.js'), 'utf8');

const TOKENS = {
  viewer: 'viewer-token-live-ui-test-0001',
  picker: 'picker-token-live-ui-test-0001',
  wms: 'wms-token-live-ui-test-00000001',
  admin: 'admin-token-live-ui-test-000001',
};
// A tablet's token bound to picker P02 (FLEETPICK_TOKENS role picker@P02).
const BOUND_TOKEN = 'tablet-token-live-ui-test-0002';
const LONG = 90_000;  // generous: a loaded 2-core machine
// Frame rate with 1,000 robots: printed, and the dashboard must draw frames.
// The issue's target of 30 frames/s is a speed target, so scripts/bench
// enforces it (FLEETPICK_UI_MIN_FPS=30), not CTest, which runs this beside
// other tests on a shared machine.
const MIN_FPS = Number(process.env.FLEETPICK_UI_MIN_FPS ?? 0);
// The snapshot rate (the server sends about 2 a second) and the stream's
// bandwidth are rates over wall time too: scripts/bench enforces them
// (FLEETPICK_UI_MIN_SNAPSHOTS_PER_S=1.5, FLEETPICK_UI_MAX_STREAM_KBPS=200);
// CTest checks only that snapshots kept coming while it measured.
const MIN_SNAPSHOTS_PER_S = Number(process.env.FLEETPICK_UI_MIN_SNAPSHOTS_PER_S ?? 0);
const MAX_STREAM_KBPS = Number(process.env.FLEETPICK_UI_MAX_STREAM_KBPS ?? Infinity);

function parseArgs(argv) {
  const out = { fleetpick: null, artifacts: null, skipFleet: false, fleetOnly: false };
  for (let i = 0; i < argv.length; i++) {
    if (argv[i] === '--fleetpick') out.fleetpick = argv[++i];
    else if (argv[i] === '--artifacts') out.artifacts = argv[++i];
    else if (argv[i] === '--skip-fleet') out.skipFleet = true;
    else if (argv[i] === '--fleet-only') out.fleetOnly = true;
    else throw new Error(`unexpected argument ${argv[i]}`);
  }
  if (!out.fleetpick || !out.artifacts) throw new Error('usage: live_ui_test.mjs --fleetpick BIN --artifacts DIR [--skip-fleet | --fleet-only]');
  return out;
}

const failures = [];
const check = (ok, message) => {
  if (!ok) failures.push(message);
  return ok;
};
const log = (text) => console.log(`live_ui_test: ${text}`);

// Starts `fleetpick serve`; resolves once it prints its port.
// `more`: further FLEETPICK_TOKENS entries.
function startServer(bin, args, name, more = []) {
  return startServe(bin, args, {
    tokens: [...Object.entries(TOKENS).map(([role, t]) => `${role}:${t}`), ...more].join(','),
    prefix: `fleetpick-ui-${name}-`,
    timeoutMs: LONG,
    name,
  });
}

const stopServer = stopServe;

async function apiCall(server, role, method, path, body, headers = {}) {
  const res = await fetch(server.url + path, {
    method,
    headers: { Authorization: `Bearer ${TOKENS[role]}`, 'Content-Type': 'application/json', ...headers },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await res.text();
  return { status: res.status, body: text ? JSON.parse(text) : null };
}

// Chromium logs every 4xx answer to fetch() as a console error. The test
// provokes some on purpose (a wrong scan): each is declared
// with expect(status, path) before and must then happen; any other console
// error fails the test.
function watch(page, name) {
  const state = { closing: false, expected: [] };
  state.expect = (status, path) => state.expected.push({ status, path });
  page.on('console', (msg) => {
    if (msg.type() !== 'error' || state.closing) return;
    const m = msg.text().match(/^Failed to load resource: the server responded with a status of (\d+)/);
    const url = msg.location()?.url ?? '';
    const i = m ? state.expected.findIndex((e) => e.status === Number(m[1]) && url.includes(e.path)) : -1;
    if (i >= 0) state.expected.splice(i, 1);
    else failures.push(`${name}: console error: ${msg.text()} (${url})`);
  });
  page.on('pageerror', (err) => failures.push(`${name}: page error: ${err.message}`));
  page.on('requestfailed', (req) => {
    // While the test holds the server stopped, a tablet's poll may time out
    // (10 s): that is the screen working, not failing.
    if (state.serverStopped && req.url().includes('/task')) return;
    if (!state.closing) failures.push(`${name}: failed request: ${req.method()} ${req.url()} (${req.failure()?.errorText})`);
  });
  page.on('response', (res) => {
    // 4xx the test provokes on purpose (a wrong scan) are
    // answers, not failures; a 5xx never is.
    if (res.status() >= 500 && !state.closing) failures.push(`${name}: ${res.status()} from ${res.url()}`);
  });
  return state;
}

async function signIn(page, url, token) {
  await page.goto(url, { waitUntil: 'load' });
  await page.fill('#token', token);
  await page.click('#signin button[type=submit]');
}

async function axe(page, name) {
  // Evaluated through the DevTools protocol, which the page's CSP does not
  // govern (a <script> tag would be refused by it, rightly).
  await page.evaluate(AXE);
  const result = await page.evaluate(async () => {
    // eslint-disable-next-line no-undef
    const r = await axe.run(document, { resultTypes: ['violations'] });
    return r.violations.map((v) => ({ id: v.id, impact: v.impact, help: v.help, nodes: v.nodes.length, target: v.nodes[0]?.target }));
  });
  const bad = result.filter((v) => v.impact === 'serious' || v.impact === 'critical');
  for (const v of bad) failures.push(`${name}: axe ${v.impact}: ${v.id} (${v.help}) on ${v.nodes} node(s), e.g. ${JSON.stringify(v.target)}`);
  log(`${name}: axe-core: ${result.length} violation(s), ${bad.length} serious or critical${result.length ? `: ${result.map((v) => `${v.id}/${v.impact}`).join(', ')}` : ''}`);
}

const tileText = (page) => page.evaluate(() => Object.fromEntries(
  [...document.querySelectorAll('.tile')].map((t) => [t.dataset.kpi, t.querySelector('.k-value').textContent])));

async function chartsHaveData(page, name) {
  const found = await page.evaluate(() => ({
    charts: [...document.querySelectorAll('.fp-chart')].map((el) => ({ id: el.id, points: Number(el.dataset.points ?? 0) })),
    robots: Number(document.getElementById('map-overlay')?.dataset.robots ?? 0),
  }));
  check(found.charts.length >= 9, `${name}: ${found.charts.length} charts (map and 8 sparklines expected)`);
  for (const c of found.charts) check(c.points > 0, `${name}: chart #${c.id} has no data`);
  check(found.robots > 0, `${name}: the map overlay drew no robots`);
  return found;
}

// ------------------------------------------------------------ scenario A --

async function pickerFlow(browser, args) {
  // Max dwell 20 min of site time (2 min of wall time at --speed 10): no
  // robot skips a stop while the test, on a loaded machine, types its scans.
  const server = await startServer(args.fleetpick, ['--speed', '10', '--pickers', 'people', '--orders', 'api',
    '--set', 'pickers.count=4', '--set', 'policy.max_dwell=20m'], 'people',
  [`tablet-2:picker@P02:${BOUND_TOKEN}`]);
  log(`server A at ${server.url}`);
  const phone = await browser.newContext({ viewport: { width: 390, height: 844 }, deviceScaleFactor: 2, isMobile: true, hasTouch: true, bypassCSP: false });
  const desk = await browser.newContext({ viewport: { width: 1400, height: 1000 }, deviceScaleFactor: 1 });
  const picker = await phone.newPage();
  const dash = await desk.newPage();
  const pickerWatch = watch(picker, 'picker');
  const dashWatch = watch(dash, 'dashboard');
  try {
    // A viewer's token opens the site but may not log pickers in: the sign
    // in says so at once.
    await signIn(picker, `${server.url}/picker`, TOKENS.viewer);
    await picker.waitForFunction(() => /viewer token: the picker screen needs a picker token/.test(document.querySelector('#signin .sub')?.textContent ?? ''), null, { timeout: LONG });

    // (1) The picker signs in and logs in on a phone-sized screen.
    await signIn(picker, `${server.url}/picker`, TOKENS.picker);
    await picker.waitForSelector('#login', { timeout: LONG });
    await picker.selectOption('#picker-id', '0');
    await picker.click('#login-button');
    await picker.waitForSelector('#who', { timeout: LONG });
    check((await picker.textContent('#who')).includes('P'), 'picker: the header does not name the picker');
    await picker.waitForSelector('#no-task-reason', { timeout: LONG });

    // A replacement tablet takes P01 over (the first one died, say): it is
    // told P01 is logged in on another tablet and offered to log it out
    // there and in here. (A session is the picker's, not the tablet's: the
    // first tablet, were it alive, would carry on as P01.) When the spare
    // logs P01 out, the first tablet says so, in words, and logs in again.
    const spare = await phone.newPage();
    const spareWatch = watch(spare, 'spare tablet');
    spareWatch.expect(409, '/session');
    await signIn(spare, `${server.url}/picker`, TOKENS.picker);
    await spare.waitForSelector('#login', { timeout: LONG });
    await spare.selectOption('#picker-id', '0');
    await spare.click('#login-button');
    await spare.waitForSelector('#take-over', { timeout: LONG });
    const told = await spare.textContent('#message');
    check(/logged in on another tablet/.test(told), `spare tablet: logging in a logged-in picker says "${told}"`);
    await spare.click('#take-over');
    await spare.waitForSelector('#who', { timeout: LONG });
    pickerWatch.expect(409, '/task');
    await spare.click('#logout');
    await spare.waitForSelector('#login', { timeout: LONG });
    await picker.waitForSelector('#login', { timeout: LONG });
    const loggedOut = await picker.textContent('#message');
    check(/You are logged out/.test(loggedOut), `picker: logged out on the other tablet, this one says "${loggedOut}"`);
    await picker.selectOption('#picker-id', '0');
    await picker.click('#login-button');
    await picker.waitForSelector('#no-task-reason', { timeout: LONG });
    spareWatch.closing = true;
    await spare.close();
    log('a spare tablet took P01 over; logged out there, the first tablet said so');

    // A tablet whose token is bound to P02 offers P02 alone (it may act for
    // no other picker), and says so, with the zone a supervisor gave P02
    // while logged out. It does not log in: P01 takes the tasks.
    const assigned = await apiCall(server, 'admin', 'PUT', '/v1/pickers/1/zone', { zone: 0 });
    check(assigned.status === 200 && assigned.body.zone === 0, `PUT /v1/pickers/1/zone answered ${assigned.status}: ${JSON.stringify(assigned.body)}`);
    const tablet = await phone.newPage();
    const tabletWatch = watch(tablet, 'bound tablet');
    await signIn(tablet, `${server.url}/picker`, BOUND_TOKEN);
    await tablet.waitForSelector('#login', { timeout: LONG });
    const offered = await tablet.$$eval('#picker-id option', (options) => options.map((o) => o.textContent));
    check(JSON.stringify(offered) === '["P02"]', `bound tablet: the login offers ${JSON.stringify(offered)}, expected ["P02"]`);
    check(/P02/.test(await tablet.textContent('#bound-note')), 'bound tablet: no note names the bound picker');
    const offeredZone = await tablet.inputValue('#zone');
    check(offeredZone === '0', `bound tablet: the login offers zone "${offeredZone}", expected P02's zone "0"`);
    await axe(tablet, 'picker login (bound token)');
    tabletWatch.closing = true;
    await tablet.close();

    // An order held for a later release is open before the dashboard opens:
    // the list starts with it (the open orders), not empty.
    const held = await apiCall(server, 'wms', 'POST', '/v1/orders',
      { external_id: 'UI-HELD', release_at: '2099-01-01T00:00:00Z', lines: [{ sku: 'SKU000370', quantity: 1 }] },
      { 'Idempotency-Key': 'live-ui-test-held' });
    check(held.status === 201, `POST /v1/orders (held) answered ${held.status}: ${JSON.stringify(held.body)}`);

    // The dashboard, signed in as admin (viewer would do; admin also may
    // use the supervisor's controls).
    await signIn(dash, `${server.url}/`, TOKENS.admin);
    await dash.waitForSelector(`#order-rows tr[data-order="${held.body.order_id}"]`, { timeout: LONG });
    await dash.waitForFunction(() => window.__fleetpickDashboard?.snapshots() >= 2, null, { timeout: LONG });
    const tilesBefore = await tileText(dash);
    // The fleet at a glance: robots by state on the legend add up to the
    // fleet, and the pickers' table lists every picker with the snapshot's state.
    const glance = await dash.evaluate(() => ({
      counted: [...document.querySelectorAll('.legend .count')].reduce((n, el) => n + Number(el.textContent), 0),
      robots: window.__fleetpickDashboard.robots().length,
      rows: [...document.querySelectorAll('#picker-rows tr')].map((tr) => [tr.children[0].textContent, tr.dataset.state]),
      summary: document.getElementById('pickers-summary').textContent,
    }));
    check(glance.counted === glance.robots, `dashboard: the legend counts ${glance.counted} robots of ${glance.robots}`);
    check(glance.rows.length === 4 && glance.rows[0][0] === 'P01' && glance.rows[0][1] !== 'logged_out',
      `dashboard: the pickers' table reads ${JSON.stringify(glance.rows)}`);
    check(/^1 of 4 logged in$/.test(glance.summary), `dashboard: the pickers' summary reads "${glance.summary}"`);

    // (6, first half) An order through the API appears in the order list.
    const submitted = await apiCall(server, 'wms', 'POST', '/v1/orders',
      { external_id: 'UI-1', lines: [{ sku: 'SKU000370', quantity: 1 }, { sku: 'SKU000149', quantity: 2 }, { sku: 'SKU000329', quantity: 1 }] },
      { 'Idempotency-Key': 'live-ui-test-1' });
    check(submitted.status === 201, `POST /v1/orders answered ${submitted.status}: ${JSON.stringify(submitted.body)}`);
    const orderId = submitted.body.order_id;
    await dash.waitForSelector(`#order-rows tr[data-order="${orderId}"]`, { timeout: LONG });
    log(`order ${orderId} is in the dashboard's order list`);

    // (2)-(4) Tasks: the first is refused once (a wrong bin), then every
    // task is confirmed by typing, except one line reported short.
    let wrongDone = false;
    let shortDone = false;
    let firstRobot = null;
    let firstStop = null;
    let lines = 0;
    const deadline = Date.now() + 4 * LONG;
    while (lines < 3 && Date.now() < deadline) {
      await picker.waitForFunction(() => document.getElementById('task')?.dataset.lineId, null, { timeout: LONG });
      const robot = await picker.getAttribute('#task', 'data-robot');
      const lineId = await picker.getAttribute('#task', 'data-line-id');
      const bin = (await picker.textContent('#task-bin')).trim();
      const sku = (await picker.textContent('#task-sku')).trim();
      if (!firstRobot) {
        firstRobot = robot;
        firstStop = await dash.evaluate((label) => window.__fleetpickDashboard.robots().find((r) => r.label === label)?.stop, robot);
        check(!!(await picker.textContent('#task-where')).match(/aisle|fiducial/), 'picker: the task does not say where');
      }
      // A task puts the focus in the scan field: a scanner gun in keyboard
      // mode types there without a tap.
      await picker.waitForFunction(() => document.activeElement?.id === 'scan', null, { timeout: LONG });
      if (!wrongDone) {
        // A wrong bin is refused at once, before the SKU, and names both.
        await picker.keyboard.type('X99999Z');
        await picker.keyboard.press('Enter');
        await picker.waitForFunction(() => document.getElementById('message').textContent.startsWith('Wrong bin'), null, { timeout: LONG });
        const text = await picker.textContent('#message');
        check(text.includes('X99999Z') && text.includes(bin), `picker: the refusal does not name both bins: "${text}"`);
        check((await picker.textContent('#scan-label')).startsWith('Scan the bin'), 'picker: after a wrong bin the screen asks for the SKU');
        check(await picker.getAttribute('#task', 'data-line-id') === lineId, 'picker: a refused scan moved on to another line');
        await picker.screenshot({ path: join(args.artifacts, 'picker-refused.png') });
        log(`wrong scan refused: "${text}"`);
        wrongDone = true;
      }
      if (!shortDone && lines === 1) {
        await picker.click('#short');
        // An empty count is asked for, not sent as 0.
        await picker.fill('#short-found', '');
        await picker.click('#short-panel button[data-reason="Damaged"]');
        await picker.waitForFunction(() => document.getElementById('message').textContent.startsWith('Enter the units you found'), null, { timeout: LONG });
        await picker.fill('#short-found', '0');
        await picker.click('#short-panel button[data-reason="Damaged"]');
        await picker.waitForFunction(() => document.getElementById('message').textContent.startsWith('Reported short'), null, { timeout: LONG });
        shortDone = true;
        log(`line ${lineId} reported short`);
      } else {
        // Scanned as a scanner set to lower case would: the codes match
        // without regard to case.
        await picker.keyboard.type(bin.toLowerCase());
        await picker.keyboard.press('Enter');
        await picker.keyboard.type(sku);
        await picker.keyboard.press('Enter');
        await picker.waitForFunction((id) => document.getElementById('message').textContent.startsWith('Picked') ||
          (document.getElementById('message').textContent.startsWith('Refused') && document.getElementById('task').dataset.lineId === id), lineId, { timeout: LONG });
        const text = await picker.textContent('#message');
        if (!check(text.startsWith('Picked'), `picker: a correct scan was refused: "${text}"`)) break;
      }
      lines++;
      if (lines === 1) {
        await picker.screenshot({ path: join(args.artifacts, 'picker-after-confirm.png') });
      }
    }
    check(lines === 3, `picker: handled ${lines} of 3 lines`);
    check(shortDone, 'picker: no line was reported short');

    // (5) The dashboard shows the first robot leave that face, and the
    // tiles change.
    await dash.waitForFunction(({ label, stop }) => {
      const r = window.__fleetpickDashboard.robots().find((x) => x.label === label);
      return r && (!['waiting', 'picking'].includes(r.state) || r.stop !== stop);
    }, { label: firstRobot, stop: firstStop }, { timeout: LONG });
    const robotId = await dash.evaluate((label) => window.__fleetpickDashboard.robots().find((r) => r.label === label).robot_id, firstRobot);
    await dash.evaluate((id) => window.__fleetpickDashboard.select(id), robotId);
    const shownState = (await dash.textContent('#robot-state')).trim();
    log(`dashboard: ${firstRobot} left fiducial ${firstStop}; its panel says "${shownState}"`);
    // The panel's details come from GET /v1/robots/{id}: no cancelled order aboard.
    await dash.waitForFunction(() => document.querySelector('#robot-cancelled')?.textContent === '–', null, { timeout: LONG });
    await dash.waitForFunction((before) => {
      const now = Object.fromEntries([...document.querySelectorAll('.tile')].map((t) => [t.dataset.kpi, t.querySelector('.k-value').textContent]));
      return now.units_per_hour !== before.units_per_hour;
    }, tilesBefore, { timeout: LONG });
    const tilesAfter = await tileText(dash);
    log(`tiles before ${JSON.stringify(tilesBefore)} after ${JSON.stringify(tilesAfter)}`);

    // (6, second half) The order completes: packed, with one short line.
    await dash.waitForSelector(`#order-rows tr[data-order="${orderId}"][data-state="packed"]`, { timeout: 2 * LONG });
    await dash.click(`#order-rows tr[data-order="${orderId}"] button`);
    await dash.waitForSelector('#order-lines tbody tr', { timeout: LONG });
    const lineStates = await dash.$$eval('#order-lines tbody tr', (rows) => rows.map((r) => r.dataset.state));
    check(lineStates.filter((s) => s === 'short').length === 1 && lineStates.filter((s) => s === 'packed').length === 2,
      `dashboard: order ${orderId} lines are ${lineStates.join(', ')}; expected two packed, one short`);
    const rowState = await dash.$eval(`#order-rows tr[data-order="${orderId}"] td.state`, (td) => td.textContent);
    check(rowState === 'packed, 1 short', `dashboard: order ${orderId}'s row says '${rowState}'; expected 'packed, 1 short'`);
    log(`order ${orderId} packed; lines ${lineStates.join(', ')}; its row: ${rowState}`);

    // The supervisor: max dwell changes live; pausing a simulated robot is
    // refused by the server and the screen says so.
    await dash.fill('#max-dwell', '75');
    await dash.click('#dwell-form button[type=submit]');
    await dash.waitForFunction(() => /applied/.test(document.getElementById('supervisor-message').textContent), null, { timeout: LONG });
    const settings = await apiCall(server, 'viewer', 'GET', '/v1/settings/dwell');
    check(settings.body.max_dwell_ms === 75000, `max dwell is ${settings.body.max_dwell_ms} ms after the change, expected 75000`);
    await dash.click('#robot-pause');
    await dash.waitForFunction(() => document.getElementById('robot-message').textContent.length > 0, null, { timeout: LONG });
    const pauseText = await dash.textContent('#robot-message');
    check(/ paused\.$/.test(pauseText), `dashboard: the pause shows "${pauseText}", expected "<robot> paused."`);
    const pausedState = await dash.textContent('#robot-state');
    check(/^paused$|[^(]\(paused\)$/.test(pausedState), `dashboard: the paused robot's state reads "${pausedState}", expected "paused" or "... (paused)"`);
    const pausedView = await apiCall(server, 'viewer', 'GET', `/v1/robots/${await dash.getAttribute('#robot-detail', 'data-robot')}`);
    check(pausedView.body.paused === true, `the server's view of the paused robot: ${JSON.stringify(pausedView.body)}`);
    await dash.click('#robot-resume');
    await dash.waitForFunction(() => / resumed\.$/.test(document.getElementById('robot-message').textContent), null, { timeout: LONG });
    log(`pause: "${pauseText}", state "${pausedState}", then resumed`);

    // An empty max dwell is refused on the page, in seconds.
    await dash.fill('#max-dwell', '');
    await dash.click('#dwell-form button[type=submit]');
    await dash.waitForFunction(() => /max dwell must be whole seconds from 1 to 3600/.test(document.getElementById('supervisor-message').textContent), null, { timeout: LONG });

    // The held order is found by its WMS number (the server is asked), and
    // its cancel asks first.
    await dash.fill('#order-q', 'UI-HELD');
    await dash.click('#order-search button[type=submit]');
    await dash.waitForFunction(() => /UI-HELD/.test(document.querySelector('#order-detail h2')?.textContent ?? ''), null, { timeout: LONG });
    const heldTitle = await dash.textContent('#order-detail h2');
    check(/queued, held until 2099-01-01 00:00 UTC$/.test(heldTitle), `dashboard: the held order reads "${heldTitle}"`);
    await dash.click('#order-cancel');
    await dash.click('#order-cancel-yes', { timeout: LONG });
    await dash.waitForFunction((id) => document.querySelector('#order-detail .message')?.textContent === `Order ${id} cancelled.`, held.body.order_id, { timeout: LONG });
    const heldAfter = await apiCall(server, 'viewer', 'GET', `/v1/orders/${held.body.order_id}`);
    check(heldAfter.body.state === 'cancelled', `the held order is ${heldAfter.body.state} after the cancel`);
    await dash.fill('#order-q', 'NO-SUCH-ORDER');
    await dash.click('#order-search button[type=submit]');
    await dash.waitForFunction(() => /No order has the WMS number "NO-SUCH-ORDER"/.test(document.getElementById('order-detail').textContent), null, { timeout: LONG });
    await dash.fill('#order-q', '');
    log('the held order was listed at load, found by its WMS number and cancelled after a confirmation');
    // Back to the state the docs' screenshot shows: UI-1 chosen, 75 s applied.
    await dash.click(`#order-rows tr[data-order="${orderId}"] button`);
    await dash.waitForFunction((id) => document.querySelector('#order-detail h2')?.textContent.startsWith(`Order ${id} `), orderId, { timeout: LONG });
    await dash.fill('#max-dwell', '75');
    await dash.click('#dwell-form button[type=submit]');
    await dash.waitForFunction(() => /applied/.test(document.getElementById('supervisor-message').textContent), null, { timeout: LONG });

    // A server that hangs (stopped, its connections open) is not "live":
    // after 5 s without a snapshot the header says so, and "live" returns
    // with the next one.
    pickerWatch.serverStopped = true;
    server.child.kill('SIGSTOP');
    try {
      await dash.waitForFunction(() => /^no data for \d+ s/.test(document.getElementById('stream-status').textContent), null, { timeout: LONG });
    } finally {
      server.child.kill('SIGCONT');
    }
    await dash.waitForFunction(() => document.getElementById('stream-status').textContent === 'live', null, { timeout: LONG });
    pickerWatch.serverStopped = false;
    log('a stopped server showed as "no data for N s", then live again');

    // No task: the picker's screen says so and lists waiting robots.
    await picker.waitForSelector('#no-task-reason', { timeout: LONG });
    await picker.screenshot({ path: join(args.artifacts, 'picker-no-task.png') });

    for (const [name, w] of [['picker', pickerWatch], ['dashboard', dashWatch]]) {
      check(w.expected.length === 0, `${name}: expected refusals that did not happen: ${JSON.stringify(w.expected)}`);
    }
    await chartsHaveData(dash, 'dashboard A');
    await axe(picker, 'picker');
    await axe(dash, 'dashboard');
    await dash.screenshot({ path: join(args.artifacts, 'dashboard-people.png'), fullPage: true });
  } finally {
    pickerWatch.closing = true;
    dashWatch.closing = true;
    await phone.close();
    await desk.close();
    await stopServer(server);
  }
}

// ------------------------------------------------------------ scenario B --

async function fleetFlow(browser, args) {
  const server = await startServer(args.fleetpick, ['--speed', '5', '--set', 'robots.count=1000', '--set', 'pickers.count=150', '--set', 'orders.rate_per_hour=20000'], 'fleet');
  log(`server B at ${server.url}`);
  const desk = await browser.newContext({ viewport: { width: 1600, height: 1100 }, deviceScaleFactor: 1 });
  const dash = await desk.newPage();
  const dashWatch = watch(dash, 'dashboard-1000');
  try {
    await signIn(dash, `${server.url}/`, TOKENS.viewer);
    await dash.waitForFunction(() => window.__fleetpickDashboard?.robots().length === 1000 &&
      window.__fleetpickDashboard.snapshots() >= 3, null, { timeout: 2 * LONG });
    // Let the fleet get going (robots leave induction one by one): measure
    // and photograph a busy map. Not a failure if the machine is too slow
    // for 100 to be out within the deadline; the count is printed.
    try {
      await dash.waitForFunction(() => window.__fleetpickDashboard.robots().filter((r) => r.state !== 'idle').length >= 100,
        null, { timeout: LONG });
    } catch {
      log('fewer than 100 robots busy within the deadline; measuring anyway');
    }
    const busy = await dash.evaluate(() => window.__fleetpickDashboard.robots().filter((r) => r.state !== 'idle').length);
    log(`1,000 robots: ${busy} not idle`);
    // Frames over 5 s of requestAnimationFrame, and the stream's bytes over
    // the same time.
    const measured = await dash.evaluate(() => new Promise((res) => {
      const d = window.__fleetpickDashboard;
      const f0 = d.frames();
      const b0 = d.streamBytes();
      const s0 = d.snapshots();
      const t0 = performance.now();
      setTimeout(() => {
        const secs = (performance.now() - t0) / 1000;
        res({ fps: (d.frames() - f0) / secs, kBps: (d.streamBytes() - b0) / 1024 / secs,
          snapshots: d.snapshots() - s0, snapshotsPerS: (d.snapshots() - s0) / secs });
      }, 5000);
    }));
    log(`1,000 robots: ${measured.fps.toFixed(1)} frames/s, event stream ${measured.kBps.toFixed(1)} kB/s, ${measured.snapshotsPerS.toFixed(2)} snapshots/s, ${await dash.evaluate(() => window.__fleetpickDashboard.skips())} skips seen`);
    check(measured.fps > 0, '1,000 robots: the dashboard drew no frame in 5 s');
    check(measured.fps >= MIN_FPS, `1,000 robots: ${measured.fps.toFixed(1)} frames/s, expected >= ${MIN_FPS}`);
    check(measured.snapshots > 0, '1,000 robots: no snapshot arrived in 5 s');
    check(measured.snapshotsPerS >= MIN_SNAPSHOTS_PER_S, `1,000 robots: ${measured.snapshotsPerS.toFixed(2)} snapshots/s, expected >= ${MIN_SNAPSHOTS_PER_S}`);
    check(measured.kBps < MAX_STREAM_KBPS, `1,000 robots: event stream ${measured.kBps.toFixed(1)} kB/s, expected < ${MAX_STREAM_KBPS}`);
    await chartsHaveData(dash, 'dashboard 1000');
    await dash.screenshot({ path: join(args.artifacts, 'dashboard-1000-robots.png'), fullPage: true });
  } finally {
    dashWatch.closing = true;
    await desk.close();
    await stopServer(server);
  }
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  args.artifacts = resolve(args.artifacts);
  mkdirSync(args.artifacts, { recursive: true });
  const browser = await chromium.launch({
    executablePath: process.env.FLEETPICK_CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  try {
    if (!args.fleetOnly) await pickerFlow(browser, args);
    if (!args.skipFleet) await fleetFlow(browser, args);
  } finally {
    await browser.close();
  }
  writeFileSync(join(args.artifacts, 'live-ui-failures.txt'), failures.join('\n') + '\n');
}

main().then(() => {
  if (failures.length) {
    for (const f of failures) console.error(`FAIL: ${f}`);
    process.exit(1);
  }
  log('PASS');
}, (err) => {
  for (const f of failures) console.error(`FAIL: ${f}`);
  console.error(`live_ui_test: ERROR: ${err.stack ?? err}`);
  process.exit(1);
});
