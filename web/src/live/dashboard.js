// The live dashboard (/; docs/ui.md): the site map with robots, pickers,
// dwell timers and skips, KPI tiles with a last-hour sparkline, alerts, the
// order list and the supervisor's controls, all from the API and its event
// stream (api.js). The layout is drawn once by the report's map renderer
// (../map.js, ECharts); robots and pickers go on a canvas laid over it and
// redrawn each animation frame (no DOM node per robot), interpolating
// positions between snapshots, so 1,000 robots stay smooth.
import './live.css';
import { createWarehouseMap } from '../map.js';
import { api, eventStream, fmtDuration, forgetToken, h, place, savedToken, tokenForm } from './api.js';

const STATES = [
  // service state -> colour (Okabe & Ito) and the legend's name
  ['driving', '#0072B2', 'driving'],
  ['waiting', '#CC79A7', 'dwelling'],
  ['picking', '#009E73', 'being served'],
  ['inducting', '#56B4E9', 'at a station'],
  ['packing', '#56B4E9', 'at a station'],
  ['idle', '#9aa3ad', 'idle'],
  ['paused', '#ffffff', 'paused'],
  ['offline', '#000000', 'out of service'],
  ['charging', '#F0E442', 'charging (or on its way)'],
];
const STATE_COLOUR = new Map(STATES.map(([s, c]) => [s, c]));
const AMBER = '#E69F00';
const RED = '#D55E00';
const AMBER_SHARE = 0.8;  // a dwell timer turns amber at 80 % of max dwell
const SKIP_SHOW_MS = 8000;
const ORDER_LIST_SIZE = 500;  // orders the list keeps, the newest changes
const HISTORY_MS = 3_600_000;
const RULES = ['next_in_sequence', 'population', 'density', 'ratio', 'active_locations', 'weighted',
  'population_then_ratio', 'robot_population', 'operator_population', 'literal_ratio', 'expected_gain'];
const TILES = [
  ['units_per_hour', 'Units / h', 'units per hour, last 15 min', (k) => k.units_per_hour, (v) => v.toFixed(0)],
  ['units_per_picker_hour', 'Units / picker-hour', 'per logged-in picker', (k) => k.units_per_picker_hour, (v) => v.toFixed(1)],
  ['dwell_mean', 'Mean dwell', 's, last 15 min', (k) => k.dwell_mean_ms / 1000, (v) => v.toFixed(1)],
  ['dwell_p95', 'p95 dwell', 's, last 15 min', (k) => k.dwell_p95_ms / 1000, (v) => v.toFixed(1)],
  ['skips_per_hour', 'Skips / h', 'stops left unserved, last 15 min', (k) => k.skips_per_hour, (v) => v.toFixed(1)],
  ['robots_waiting', 'Robots waiting', 'now, for a picker', (k) => k.robots_waiting, (v) => v.toFixed(0)],
  ['backlog_orders', 'Order backlog', 'orders not yet on a robot', (k) => k.backlog_orders, (v) => v.toFixed(0)],
  ['late_orders', 'Late orders', 'past due, not packed', (k) => k.late_orders, (v) => v.toFixed(0)],
];

const app = document.getElementById('app');
const S = {
  site: null,
  layout: null,
  map: null,
  transform: null,
  robots: [],        // latest snapshot's robots
  prevPos: new Map(),  // robot id -> [x, y] of the snapshot before
  pickers: [],
  kpis: null,
  snapshotAt: 0,     // site ms of the latest snapshot
  snapshotWall: 0,   // performance.now() when it arrived
  interval: 500,
  snapshots: 0,
  history: new Map(TILES.map(([key]) => [key, []])),
  skips: [],         // {at wall, from, to}
  skipCount: 0,
  orders: new Map(), // id -> {id, external_id, state, robot}
  selectedRobot: null,
  selectedOrder: null,
  dwell: null,       // settings
  alertNodes: new Map(),
  orderRows: new Map(),  // order id -> its <tr>, reused across renders
  robotLabels: [],   // by robot id (GET /v1/robots once; the stream sends ids)
  pickerLabels: [],
  robotDetail: null, // GET /v1/robots/{selected}
  streamOk: false,   // the event stream is connected
  stalled: false,    // ... but has sent no snapshot for STALL_MS
  cancelAsked: null, // the order whose cancel waits for its confirmation
  cancelTimer: null, // ... until this timer withdraws the question
  frames: 0,
  stream: null,
  drawn: 0,
};

function siteNow() {
  return S.snapshotAt + (performance.now() - S.snapshotWall) * (S.site?.speed ?? 1);
}

async function start(site) {
  S.site = site;
  buildPage();
  try {
    S.layout = await api('GET', '/v1/layout');
  } catch (err) {
    showError(`The site layout could not be loaded: ${err.message}`);
  }
  if (S.layout) {
    S.map = createWarehouseMap(document.getElementById('map'), S.layout, { autoHeight: true, maxPlotHeight: 600 });
    fitOverlay();
    window.addEventListener('resize', () => { S.map.resize(); fitOverlay(); });
  }
  refreshDwell();
  try {
    S.robotLabels = (await api('GET', '/v1/robots')).robots.map((r) => r.label);
    const pickers = (await api('GET', '/v1/pickers')).pickers;
    S.pickerLabels = pickers.map((p) => p.label);
    fillPickerSelect();
  } catch (err) {
    showError(err.message);
  }
  // fleet: the snapshot in compact columns (FleetEvent), ~20 bytes a robot.
  S.stream = eventStream(['fleet', 'skip', 'order_state', 'assignment'], onEvent, (text, ok) => {
    S.streamOk = ok;
    streamStatus(text, ok);
  });
  requestAnimationFrame(frame);
  setInterval(refreshSelectedOrder, 2000);
  setInterval(refreshRobotDetail, 2000);
  setInterval(checkStall, 1000);
  loadOpenOrders();
  loadKpiHistory();
}

// The sparklines start with the server's last hour (GET /v1/kpis/history),
// not empty; the stream's snapshots add to them.
async function loadKpiHistory() {
  let history;
  try {
    history = await api('GET', '/v1/kpis/history');
  } catch (err) {
    showError(`The key figures' history could not be loaded: ${err.message}`);
    return;
  }
  for (const [key, , , get] of TILES) {
    const hist = S.history.get(key);
    const first = hist.length ? hist[0][0] : Infinity;
    const before = history.points.map((k) => [Date.parse(k.at), get(k)]).filter(([t]) => t < first);
    hist.unshift(...before);
    spark(document.getElementById(`spark-${key}`), hist);
  }
}

function streamStatus(text, ok) {
  const el = document.getElementById('stream-status');
  if (el.textContent !== text) el.textContent = text;
  el.className = `status ${ok ? 'ok' : 'bad'}`;
}

// Snapshots come twice a second: a connected stream that has sent none
// for STALL_MS is a server that hangs (or a network that holds the
// connection open), and the screen must not go on saying "live".
const STALL_MS = 5000;
function checkStall() {
  if (!S.streamOk || S.snapshots === 0) return;
  const quiet = performance.now() - S.snapshotWall;
  S.stalled = quiet > STALL_MS;
  if (S.stalled) streamStatus(`no data for ${Math.round(quiet / 1000)} s: the figures and the map are as of then`, false);
}

// The list starts with the orders not yet packed or cancelled (then the
// event stream keeps it current): a supervisor opens the page to follow
// the site's open orders, not only those that change from now on.
// The list holds 500: the orders on robots are read first and the queued
// last, so that with a long queue the ones in progress are the ones kept
// (each read goes behind the others, and the list drops from the back).
async function loadOpenOrders() {
  try {
    let room = ORDER_LIST_SIZE;
    for (const state of ['picked', 'picking', 'assigned', 'queued']) {
      let after = null;
      while (room > 0) {
        const page = await api('GET', `/v1/orders?state=${state}&limit=${Math.min(500, room)}${after === null ? '' : `&after=${after}`}`);
        for (const o of page.orders) {
          if (S.orders.has(o.order_id)) continue;  // the stream was first
          room--;
          noteOrder(o.order_id, { external_id: o.external_id, state: o.state,
            robot: robotLabelOf(o.robot_id) }, { oldest: true });
        }
        if (page.next_after === null || !page.orders.length) break;
        after = page.next_after;
      }
    }
  } catch (err) {
    showError(`The open orders could not be loaded: ${err.message}`);
  }
}

function showError(text) {
  document.getElementById('page-message').textContent = text;
}

function buildPage() {
  const tiles = h('section', { class: 'tiles', id: 'kpi-tiles', 'aria-label': 'Key figures' },
    TILES.map(([key, label, unit]) => h('div', { class: 'tile', id: `tile-${key}`, 'data-kpi': key },
      h('div', { class: 'k-label', text: label }),
      h('div', { class: 'k-value', id: `kpi-${key}`, text: '–' }),
      h('div', { class: 'k-unit', text: unit }),
      h('canvas', { class: 'fp-chart spark', id: `spark-${key}`, 'data-points': '0', role: 'img', 'aria-label': `${label}, last hour` }))));
  const legend = h('div', { class: 'legend', 'aria-label': 'Map legend' },
    // With each state, how many robots are in it now: the fleet at a glance.
    STATES.filter(([s]) => s !== 'packing').map(([s, c, name]) => h('span', {}, h('i', { style: `background:${c}` }), name,
      ' ', h('b', { class: 'count', id: `count-${s}`, 'data-state': s, text: '–' }))),
    h('span', {}, h('i', { style: `background:#fff;border:3px solid ${AMBER}` }), `dwell ≥ ${AMBER_SHARE * 100} % of max`),
    h('span', {}, h('i', { style: `background:#fff;border:3px solid ${RED}` }), 'dwell past max'),
    h('span', {}, h('i', { style: 'background:#fff;border-radius:0' }), 'picker (line: the robot it heads to)'),
    h('span', {}, h('i', { style: `background:${RED};border-radius:0;height:3px` }), 'skip (from → to)'));
  const mapCard = h('section', { class: 'card' },
    h('h2', { text: 'Site map' }),
    h('div', { class: 'map-wrap' },
      h('div', { id: 'map', class: 'fp-chart map', 'data-points': '0', role: 'img', 'aria-label': 'Live map of robots and pickers' }),
      h('canvas', { id: 'map-overlay', 'data-robots': '0', 'aria-hidden': 'true' })),
    legend);
  const skipsCard = h('section', { class: 'card' }, h('h2', { text: 'Skips as they happen' }),
    h('ul', { class: 'feed', id: 'skips', 'aria-live': 'off', tabindex: '0', 'aria-label': 'Skips, newest first' }));
  const alertsCard = h('section', { class: 'card alerts' },
    h('h2', { text: 'Alerts' }),
    h('div', { class: 'row' },
      h('label', { for: 'alert-wait', text: 'Robot waiting longer than (min)' }),
      h('input', { id: 'alert-wait', type: 'number', min: '0.5', step: '0.5', value: '2', style: 'width:6em' })),
    h('div', { id: 'alerts' }));
  const robotCard = h('section', { class: 'card robot-detail', id: 'robot-detail' },
    h('h2', { text: 'Robot' }), h('p', { class: 'sub', text: 'Choose an alert or click a robot on the map.' }));
  const supervisor = h('section', { class: 'card', id: 'supervisor' },
    h('h2', { text: 'Supervisor' }),
    h('p', { class: 'sub', text: 'Needs an admin token; the server logs each change with the token\'s name.' }),
    h('form', { id: 'dwell-form', class: 'row' },
      h('div', {}, h('label', { for: 'max-dwell', text: 'Max dwell (s)' }), h('input', { id: 'max-dwell', type: 'number', min: '1', max: '3600', style: 'width:6em' })),
      h('div', {}, h('label', { for: 'rule', text: 'Skip rule' }), h('select', { id: 'rule' }, RULES.map((r) => h('option', { value: r, text: r })))),
      h('div', {}, h('label', { for: 'skipping', text: 'Skipping' }), h('select', { id: 'skipping' }, h('option', { value: 'true', text: 'on' }), h('option', { value: 'false', text: 'off' }))),
      h('button', { type: 'submit', class: 'primary', text: 'Apply' })),
    h('form', { id: 'zone-form', class: 'row' },
      h('div', {}, h('label', { for: 'zone-picker', text: 'Picker' }), h('select', { id: 'zone-picker' })),
      h('div', {}, h('label', { for: 'zone-zone', text: 'Zone' }), h('select', { id: 'zone-zone' },
        h('option', { value: '', text: 'whole site' }), (S.site.zones ?? []).map((z) => h('option', { value: String(z), text: `zone ${z}` })))),
      h('button', { type: 'submit', class: 'primary', text: 'Reassign' })),
    h('p', { class: 'message', id: 'supervisor-message', role: 'status' }),
    h('ul', { class: 'feed audit', id: 'changes' }));
  const ordersCard = h('section', { class: 'card', id: 'orders' },
    h('h2', { text: 'Orders' }),
    h('form', { id: 'order-search', class: 'row' },
      h('div', {}, h('label', { for: 'order-q', text: 'Order id or WMS number' }), h('input', { id: 'order-q', type: 'search', style: 'width:12em' })),
      h('button', { type: 'submit', text: 'Find' })),
    h('div', { class: 'orders-table' }, h('table', {},
      h('thead', {}, h('tr', {}, ['Id', 'WMS number', 'State', 'Robot'].map((t) => h('th', { scope: 'col', text: t })))),
      h('tbody', { id: 'order-rows' }))),
    h('div', { id: 'order-detail' }));
  app.replaceChildren(
    h('header', { class: 'dash-head' },
      h('h1', { text: `${S.site.name} — live` }),
      h('span', { class: 'status', id: 'stream-status', text: 'connecting…' }),
      h('span', { class: 'status', id: 'site-clock' }),
      h('button', { type: 'button', class: 'plain', text: 'Sign out', onclick: () => { forgetToken(); location.reload(); } })),
    h('p', { class: 'message error', id: 'page-message', role: 'alert' }),
    tiles,
    h('div', { class: 'dash-grid' },
      h('div', { class: 'side' }, mapCard, skipsCard, ordersCard),
      h('div', { class: 'side' }, alertsCard, robotCard, pickersCard(), supervisor)));
  document.getElementById('dwell-form').addEventListener('submit', applyDwell);
  document.getElementById('zone-form').addEventListener('submit', applyZone);
  document.getElementById('order-search').addEventListener('submit', searchOrder);
  document.getElementById('order-q').addEventListener('input', renderOrders);
  document.getElementById('map').addEventListener('click', onMapClick);
}

// ------------------------------------------------------------ the map --

function fitOverlay() {
  const el = document.getElementById('map');
  const canvas = document.getElementById('map-overlay');
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.round(el.clientWidth * dpr);
  canvas.height = Math.round(el.clientHeight * dpr);
  canvas.style.width = `${el.clientWidth}px`;
  canvas.style.height = `${el.clientHeight}px`;
  const b = S.layout.bounds;
  const p0 = S.map.chart.convertToPixel({ gridIndex: 0 }, [b.min_x, b.min_y]);
  const p1 = S.map.chart.convertToPixel({ gridIndex: 0 }, [b.max_x, b.max_y]);
  const ax = (p1[0] - p0[0]) / (b.max_x - b.min_x);
  const ay = (p1[1] - p0[1]) / (b.max_y - b.min_y);
  S.transform = { ax, bx: p0[0] - ax * b.min_x, ay, by: p0[1] - ay * b.min_y, dpr, pxPerM: Math.abs(ax) };
}

function toPx(x, y) {
  const t = S.transform;
  return [t.ax * x + t.bx, t.ay * y + t.by];
}

function robotPos(r, share) {
  const prev = S.prevPos.get(r.robot_id);
  const x = r.pose.x;
  const y = r.pose.y;
  if (!prev) return [x, y];
  return [prev[0] + (x - prev[0]) * share, prev[1] + (y - prev[1]) * share];
}

function dwellLevel(r, now) {
  if (r.dwell_started === null || !S.dwell) return null;
  const dwell = now - r.dwell_started;
  const max = S.dwell.max_dwell_ms;
  if (dwell >= max) return 'red';
  if (dwell >= AMBER_SHARE * max) return 'amber';
  return null;
}

function frame() {
  S.frames++;
  if (S.transform) draw();
  requestAnimationFrame(frame);
}

function draw() {
  const canvas = document.getElementById('map-overlay');
  const ctx = canvas.getContext('2d');
  const t = S.transform;
  ctx.setTransform(t.dpr, 0, 0, t.dpr, 0, 0);
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const now = siteNow();
  const share = Math.min(1, (performance.now() - S.snapshotWall) / S.interval);
  const radius = Math.max(2.5, Math.min(7, 0.45 * t.pxPerM));
  const pos = new Map();
  for (const r of S.robots) pos.set(r.robot_id, toPx(...robotPos(r, share)));

  // Skips: an arrow from where the robot left to where it went, fading.
  const wall = performance.now();
  S.skips = S.skips.filter((s) => wall - s.wall < SKIP_SHOW_MS);
  ctx.lineWidth = 2.5;
  for (const s of S.skips) {
    ctx.globalAlpha = 1 - (wall - s.wall) / SKIP_SHOW_MS;
    const [x0, y0] = toPx(s.from.pose.x, s.from.pose.y);
    const [x1, y1] = toPx(s.to.pose.x, s.to.pose.y);
    ctx.strokeStyle = RED;
    ctx.beginPath();
    ctx.moveTo(x0, y0);
    ctx.lineTo(x1, y1);
    const a = Math.atan2(y1 - y0, x1 - x0);
    ctx.moveTo(x1, y1);
    ctx.lineTo(x1 - 9 * Math.cos(a - 0.4), y1 - 9 * Math.sin(a - 0.4));
    ctx.moveTo(x1, y1);
    ctx.lineTo(x1 - 9 * Math.cos(a + 0.4), y1 - 9 * Math.sin(a + 0.4));
    ctx.stroke();
  }
  ctx.globalAlpha = 1;

  // Pickers, with a line to the robot each heads to.
  ctx.setLineDash([4, 3]);
  ctx.lineWidth = 1.5;
  ctx.strokeStyle = '#101418';
  ctx.beginPath();
  for (const p of S.pickers) {
    if (!p.position || p.heading_to === null || p.heading_to === undefined) continue;
    const to = pos.get(p.heading_to);
    if (!to) continue;
    const [x, y] = toPx(p.position.x, p.position.y);
    ctx.moveTo(x, y);
    ctx.lineTo(to[0], to[1]);
  }
  ctx.stroke();
  ctx.setLineDash([]);

  // Robots, one path per colour (cheap for 1,000 of them).
  const byColour = new Map();
  const rings = { amber: [], red: [] };
  for (const r of S.robots) {
    const c = STATE_COLOUR.get(r.state) ?? '#9aa3ad';
    if (!byColour.has(c)) byColour.set(c, []);
    byColour.get(c).push(pos.get(r.robot_id));
    const level = dwellLevel(r, now);
    if (level) rings[level].push(pos.get(r.robot_id));
  }
  ctx.lineWidth = 1;
  ctx.strokeStyle = '#000';
  for (const [c, points] of byColour) {
    ctx.fillStyle = c;
    ctx.beginPath();
    for (const [x, y] of points) {
      ctx.moveTo(x + radius, y);
      ctx.arc(x, y, radius, 0, 2 * Math.PI);
    }
    ctx.fill();
    ctx.stroke();
  }
  ctx.lineWidth = 3;
  for (const [level, colour] of [['amber', AMBER], ['red', RED]]) {
    ctx.strokeStyle = colour;
    ctx.beginPath();
    for (const [x, y] of rings[level]) {
      ctx.moveTo(x + radius + 3, y);
      ctx.arc(x, y, radius + 3, 0, 2 * Math.PI);
    }
    ctx.stroke();
  }
  // Dwell timers as text when there is room.
  if (S.robots.length <= 200) {
    ctx.font = '11px system-ui, sans-serif';
    ctx.fillStyle = '#101418';
    for (const r of S.robots) {
      if (r.dwell_started === null) continue;
      const [x, y] = pos.get(r.robot_id);
      ctx.fillText(`${r.label} ${Math.max(0, Math.round((now - r.dwell_started) / 1000))}s`, x + radius + 4, y - radius);
    }
  }
  // Pickers on top.
  ctx.fillStyle = '#ffffff';
  ctx.strokeStyle = '#101418';
  ctx.lineWidth = 2;
  const ps = Math.max(5, radius * 1.6);
  for (const p of S.pickers) {
    if (!p.position) continue;
    const [x, y] = toPx(p.position.x, p.position.y);
    ctx.fillRect(x - ps / 2, y - ps / 2, ps, ps);
    ctx.strokeRect(x - ps / 2, y - ps / 2, ps, ps);
  }
  // The selected robot.
  const sel = S.selectedRobot !== null ? pos.get(S.selectedRobot) : null;
  if (sel) {
    ctx.strokeStyle = '#101418';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.arc(sel[0], sel[1], radius + 9, 0, 2 * Math.PI);
    ctx.stroke();
  }
  S.drawn = S.robots.length;
  canvas.dataset.robots = String(S.robots.length);
  canvas.dataset.pickers = String(S.pickers.filter((p) => p.position).length);
}

function onMapClick(e) {
  if (!S.transform) return;
  const rect = e.currentTarget.getBoundingClientRect();
  const x = e.clientX - rect.left;
  const y = e.clientY - rect.top;
  let best = null;
  let bestD = 15 * 15;
  for (const r of S.robots) {
    const [px, py] = toPx(r.pose.x, r.pose.y);
    const d = (px - x) ** 2 + (py - y) ** 2;
    if (d < bestD) { bestD = d; best = r.robot_id; }
  }
  if (best !== null) selectRobot(best);
}

// --------------------------------------------------------- the stream --

// A FleetEvent's columns as objects (robot i is robot id i).
function fromFleet(f) {
  const at = Date.parse(f.at);
  const r = f.robots;
  const robots = r.state.map((st, i) => ({
    robot_id: i,
    label: S.robotLabels[i] ?? `#${i}`,
    state: r.states[st],
    pose: { x: r.x_dm[i] / 10, y: r.y_dm[i] / 10 },
    dwell_started: r.dwell_ms[i] >= 0 ? at - r.dwell_ms[i] : null,
    stop: r.stop[i] >= 0 ? r.stop[i] : null,
  }));
  const p = f.pickers;
  const pickers = p.state.map((st, i) => ({
    picker_id: i,
    label: S.pickerLabels[i] ?? `#${i}`,
    state: p.states[st],
    zone: p.zone[i] >= 0 ? p.zone[i] : null,
    position: p.x_dm[i] === null ? null : { x: p.x_dm[i] / 10, y: p.y_dm[i] / 10 },
    heading_to: p.heading_to[i] >= 0 ? p.heading_to[i] : null,
  }));
  return { at: f.at, kpis: f.kpis, robots, pickers };
}

function onEvent(type, data) {
  if (type === 'fleet') onSnapshot(fromFleet(data));
  else if (type === 'skip') onSkip(data);
  else if (type === 'order_state') {
    // queued -> queued announces a new order; never let it undo a later state.
    const known = S.orders.has(data.order_id);
    noteOrder(data.order_id, {
      external_id: data.external_id,
      state: known && data.from === data.to ? undefined : data.to,
      short: data.to === 'packed' ? data.lines_short : undefined,
    });
  }
  else if (type === 'assignment') for (const id of data.orders) noteOrder(id, { state: 'assigned', robot: data.robot_label });
}

function onSnapshot(s) {
  const wall = performance.now();
  if (S.snapshots > 0) S.interval = Math.max(100, Math.min(2000, wall - S.snapshotWall));
  S.prevPos = new Map(S.robots.map((r) => [r.robot_id, [r.pose.x, r.pose.y]]));
  S.robots = s.robots;
  S.pickers = s.pickers;
  S.kpis = s.kpis;
  S.snapshotAt = Date.parse(s.at);
  S.snapshotWall = wall;
  S.snapshots++;
  if (S.stalled) {
    S.stalled = false;
    streamStatus('live', true);
  }
  document.getElementById('site-clock').textContent = `site time ${new Date(S.snapshotAt).toISOString().slice(11, 19)} UTC · ×${S.site.speed}`;
  updateTiles();
  updateAlerts();
  updateCounts();
  updatePickers();
  renderRobot();
}

function onSkip(s) {
  S.skips.push({ wall: performance.now(), from: s.from, to: s.to });
  S.skipCount++;
  const chosen = (s.candidates ?? []).find((c) => c.fiducial === s.to.fiducial);
  const feed = document.getElementById('skips');
  feed.prepend(h('li', {},
    h('b', { text: s.robot_label }), ` ${place(s.from)} → ${place(s.to)} · rule ${s.rule}`,
    chosen ? ` · score ${chosen.score.toFixed(3)}` : '',
    ` · waited ${fmtDuration(s.dwell_ms)} of ${fmtDuration(s.max_dwell_ms)}`,
    s.reason ? ` · ${s.reason}` : ''));
  while (feed.children.length > 50) feed.lastChild.remove();
  feed.dataset.count = String(S.skipCount);
}

// ------------------------------------------------------------- tiles --

function updateTiles() {
  const at = S.snapshotAt;
  for (const [key, , , get, format] of TILES) {
    const v = get(S.kpis);
    document.getElementById(`kpi-${key}`).textContent = format(v);
    const hist = S.history.get(key);
    // One point per 5 s of site time at most: an hour is at most 720.
    if (!hist.length || at - hist[hist.length - 1][0] >= 5000) hist.push([at, v]);
    else hist[hist.length - 1] = [hist[hist.length - 1][0], v];
    while (hist.length && hist[0][0] < at - HISTORY_MS) hist.shift();
    spark(document.getElementById(`spark-${key}`), hist);
  }
}

function spark(canvas, points) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth || 150;
  const hgt = canvas.clientHeight || 34;
  if (canvas.width !== Math.round(w * dpr)) { canvas.width = Math.round(w * dpr); canvas.height = Math.round(hgt * dpr); }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, hgt);
  canvas.dataset.points = String(points.length);
  if (!points.length) return;
  const t1 = points[points.length - 1][0];
  const t0 = Math.min(points[0][0], t1 - 60_000);
  let lo = Infinity;
  let hi = -Infinity;
  for (const [, v] of points) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  if (hi - lo < 1e-9) { hi = lo + 1; lo -= 0; }
  ctx.strokeStyle = '#005a8e';
  ctx.lineWidth = 1.5;
  ctx.beginPath();
  points.forEach(([t, v], i) => {
    const x = ((t - t0) / (t1 - t0 || 1)) * (w - 2) + 1;
    const y = hgt - 2 - ((v - lo) / (hi - lo)) * (hgt - 4);
    if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
  });
  ctx.stroke();
}

// ------------------------------------------------------------ alerts --

// Robots by state, on the legend (a station counts induction and packing).
function updateCounts() {
  const counts = new Map();
  for (const r of S.robots) {
    const s = r.state === 'packing' ? 'inducting' : r.state;
    counts.set(s, (counts.get(s) ?? 0) + 1);
  }
  for (const [s] of STATES) {
    const el = document.getElementById(`count-${s}`);
    const text = String(counts.get(s) ?? 0);
    if (el && el.textContent !== text) el.textContent = text;
  }
}

// Who is on shift and what each does: logged in or not, zone, the robot it
// heads to. Rows are kept per picker and updated in place.
function pickersCard() {
  return h('section', { class: 'card', id: 'pickers' },
    h('h2', {}, 'Pickers ', h('span', { class: 'sub', id: 'pickers-summary' })),
    h('div', { class: 'orders-table', tabindex: '0', 'aria-label': 'Pickers' }, h('table', {},
      h('thead', {}, h('tr', {}, ['Picker', 'State', 'Zone', 'Heading to'].map((t) => h('th', { scope: 'col', text: t })))),
      h('tbody', { id: 'picker-rows' }))));
}

function updatePickers() {
  const body = document.getElementById('picker-rows');
  if (!body) return;
  while (body.children.length < S.pickers.length) body.append(h('tr', {}, h('th', { scope: 'row' }), h('td'), h('td'), h('td')));
  while (body.children.length > S.pickers.length) body.lastChild.remove();
  let on = 0;
  S.pickers.forEach((p, i) => {
    const tr = body.children[i];
    const out = p.state === 'logged_out';
    if (!out) on++;
    tr.dataset.state = p.state;
    const heading = p.heading_to === null ? '–' : (S.robotLabels[p.heading_to] ?? `#${p.heading_to}`);
    const texts = [p.label, p.state.replaceAll('_', ' '), out ? '–' : (p.zone === null ? 'whole site' : `zone ${p.zone}`), heading];
    texts.forEach((text, c) => { if (tr.children[c].textContent !== text) tr.children[c].textContent = text; });
  });
  const summary = `${on} of ${S.pickers.length} logged in`;
  const el = document.getElementById('pickers-summary');
  if (el.textContent !== summary) el.textContent = summary;
}

function updateAlerts() {
  const box = document.getElementById('alerts');
  const limit = Number(document.getElementById('alert-wait').value || 2) * 60_000;
  const now = S.snapshotAt;
  const alerts = [];
  for (const r of S.robots) {
    if (r.state === 'offline') alerts.push({ cls: 'red', robot: r.robot_id, text: `${r.label} is out of service` });
    if (r.state === 'waiting' && r.dwell_started !== null) {
      const waited = now - r.dwell_started;
      if (waited > limit) alerts.push({ cls: 'amber', robot: r.robot_id, text: `${r.label} waiting ${fmtDuration(waited)} at fiducial ${r.stop}` });
    }
  }
  for (const z of S.site.zones ?? []) {
    // Staff serving a station (at_station) pick nowhere meanwhile.
    const covered = S.pickers.some((p) => p.state !== 'logged_out' && p.state !== 'at_station' &&
      (p.zone === null || p.zone === z));
    if (!covered) {
      alerts.push({ cls: 'amber', robot: null, text: `Zone ${z} has no picker` });
    }
  }
  // Kept per alert (keyed by robot or zone) and updated in place, so that
  // a click is not lost to a re-render.
  const keep = new Map();
  const items = alerts.slice(0, 30).map((a) => {
    const key = `${a.robot ?? 'zone'}:${a.robot === null ? a.text : a.cls}`;
    let el = S.alertNodes.get(key);
    if (!el) {
      el = h('button', { type: 'button', disabled: a.robot === null, onclick: () => a.robot !== null && selectRobot(a.robot) });
      if (a.robot !== null) el.dataset.robot = String(a.robot);
    }
    el.className = a.cls;
    if (el.textContent !== a.text) el.textContent = a.text;
    keep.set(key, el);
    return el;
  });
  S.alertNodes = keep;
  if (alerts.length > 30) items.push(h('p', { class: 'sub', text: `and ${alerts.length - 30} more` }));
  if (!alerts.length) items.push(h('p', { class: 'sub', text: 'No alerts.' }));
  replaceIfChanged(box, items);
  box.dataset.count = String(alerts.length);
}

// Puts `nodes` in `box` unless they are there already in that order (moving
// a node under the pointer can cost a click).
function replaceIfChanged(box, nodes) {
  const now = box.children;
  if (now.length === nodes.length && nodes.every((n, i) => now[i] === n)) return;
  box.replaceChildren(...nodes);
}

// ------------------------------------------------------------- robots --

function selectRobot(id) {
  S.selectedRobot = id;
  S.robotDetail = null;
  renderRobot();
  refreshRobotDetail();
  document.getElementById('map').scrollIntoView({ block: 'nearest' });
}

// The panel is built once per selected robot and its texts updated in place:
// a button rebuilt twice a second would lose clicks (press and release on
// different nodes).
function renderRobot() {
  const box = document.getElementById('robot-detail');
  const r = S.robots.find((x) => x.robot_id === S.selectedRobot);
  if (!r) return;
  if (box.dataset.robot !== String(r.robot_id)) {
    box.dataset.robot = String(r.robot_id);
    const id = r.robot_id;
    box.replaceChildren(
      h('h2', { id: 'robot-title' }),
      h('dl', {},
        h('dt', { text: 'State' }), h('dd', { id: 'robot-state' }),
        h('dt', { text: 'Stop' }), h('dd', { id: 'robot-stop' }),
        h('dt', { text: 'Dwell' }), h('dd', { id: 'robot-dwell' }),
        h('dt', { text: 'Orders' }), h('dd', { id: 'robot-orders' }),
        h('dt', { text: 'Stops left' }), h('dd', { id: 'robot-stops-left' }),
        h('dt', { text: 'Cancelled orders aboard' }), h('dd', { id: 'robot-cancelled' })),
      h('div', { class: 'row' },
        h('button', { type: 'button', id: 'robot-pause', text: 'Pause', onclick: () => pauseRobot(id, true) }),
        h('button', { type: 'button', id: 'robot-resume', text: 'Resume', onclick: () => pauseRobot(id, false) })),
      h('p', { class: 'message', id: 'robot-message', role: 'status' }));
  }
  const d = S.robotDetail?.robot_id === r.robot_id ? S.robotDetail : null;
  const set = (id, text) => {
    const el = document.getElementById(id);
    if (el.textContent !== text) el.textContent = text;
  };
  set('robot-title', `Robot ${r.label}`);
  set('robot-state', d?.paused && r.state !== 'paused' ? `${r.state} (paused)` : r.state);
  set('robot-stop', d ? place(d.current_stop) : (r.stop === null ? '–' : `fiducial ${r.stop}`));
  set('robot-dwell', r.dwell_started !== null ? fmtDuration(S.snapshotAt - r.dwell_started) : '–');
  set('robot-orders', d ? (d.orders.join(', ') || '–') : '…');
  set('robot-stops-left', d ? String(d.stops_left) : '…');
  // Units of orders cancelled while it was out of service: to packing.
  set('robot-cancelled', d ? (d.cancelled_aboard.join(', ') || '–') : '…');
}

async function refreshRobotDetail() {
  if (S.selectedRobot === null) return;
  const msg = document.getElementById('robot-message');
  try {
    S.robotDetail = await api('GET', `/v1/robots/${S.selectedRobot}`);
    renderRobot();
    // A refresh's failure goes with the next answer; an action's message stays.
    if (msg?.dataset.from === 'refresh') {
      msg.textContent = '';
      delete msg.dataset.from;
    }
  } catch (err) {
    if (!msg) return;
    msg.textContent = `The robot's details could not be refreshed: ${err.message}`;
    msg.className = 'message error';
    msg.dataset.from = 'refresh';
  }
}

async function pauseRobot(id, pause) {
  const msg = document.getElementById('robot-message');
  const label = S.robotLabels[id] ?? `#${id}`;
  const before = S.robotDetail?.robot_id === id ? S.robotDetail.paused : undefined;
  delete msg.dataset.from;
  try {
    const view = await api('POST', `/v1/robots/${id}/${pause ? 'pause' : 'resume'}`);
    // The answer is the robot's view: show "(paused)" at once, not at the
    // next detail refresh.
    if (S.selectedRobot === id) {
      S.robotDetail = view;
      renderRobot();
    }
    if (before === pause) {
      msg.textContent = `${label} was ${pause ? 'paused' : 'not paused'} already.`;
      msg.className = 'message';
      return;
    }
    msg.textContent = `${label} ${pause ? 'paused' : 'resumed'}.`;
    msg.className = 'message ok';
    logChange(`${pause ? 'Paused' : 'Resumed'} ${label}`);
  } catch (err) {
    msg.textContent = `Not done: ${err.message}`;
    msg.className = 'message error';
  }
}

// --------------------------------------------------------- supervisor --

async function refreshDwell() {
  try {
    S.dwell = await api('GET', '/v1/settings/dwell');
    document.getElementById('max-dwell').value = String(Math.round(S.dwell.max_dwell_ms / 1000));
    document.getElementById('rule').value = S.dwell.rule;
    document.getElementById('skipping').value = String(S.dwell.skipping_enabled);
  } catch (err) {
    showError(err.message);
  }
}

function supervisorMessage(text, ok) {
  const el = document.getElementById('supervisor-message');
  el.textContent = text;
  el.className = `message ${ok ? 'ok' : 'error'}`;
}

function logChange(text) {
  const list = document.getElementById('changes');
  // In site time, as the header's clock (at --speed 5 the wall clock is not it).
  const at = S.snapshots > 0 ? new Date(siteNow()).toISOString().slice(11, 19) : new Date().toISOString().slice(11, 19);
  list.prepend(h('li', { text: `${at} ${text}` }));
}

async function applyDwell(e) {
  e.preventDefault();
  const field = document.getElementById('max-dwell').value.trim();
  const seconds = field === '' ? NaN : Number(field);
  if (!Number.isInteger(seconds) || seconds < 1 || seconds > 3600) {
    supervisorMessage(`Not applied: max dwell must be whole seconds from 1 to 3600${field === '' ? '' : `, not ${field}`}.`, false);
    return;
  }
  supervisorMessage('', true);
  const patch = {
    max_dwell_ms: seconds * 1000,
    rule: document.getElementById('rule').value,
    skipping_enabled: document.getElementById('skipping').value === 'true',
  };
  try {
    S.dwell = await api('PATCH', '/v1/settings/dwell', patch);
    supervisorMessage(`Dwell settings applied: max dwell ${S.dwell.max_dwell_ms / 1000} s, rule ${S.dwell.rule}, skipping ${S.dwell.skipping_enabled ? 'on' : 'off'}.`, true);
    logChange(`Max dwell ${S.dwell.max_dwell_ms / 1000} s, rule ${S.dwell.rule}`);
  } catch (err) {
    supervisorMessage(`Not applied: ${err.message}`, false);
  }
}

function fillPickerSelect() {
  document.getElementById('zone-picker').replaceChildren(
    ...S.pickerLabels.map((label, id) => h('option', { value: String(id), text: label })));
}

async function applyZone(e) {
  e.preventDefault();
  const id = Number(document.getElementById('zone-picker').value);
  const zone = document.getElementById('zone-zone').value;
  try {
    const p = await api('PUT', `/v1/pickers/${id}/zone`, { zone: zone === '' ? null : Number(zone) });
    const where = p.zone === null ? 'the whole site' : `zone ${p.zone}`;
    supervisorMessage(p.state === 'logged_out'
      ? `${p.label} is logged out: ${where} is offered at its next log in.`
      : `${p.label} now picks in ${where}.`, true);
    logChange(`${p.label} → ${p.zone === null ? 'whole site' : `zone ${p.zone}`}`);
  } catch (err) {
    supervisorMessage(`Not applied: ${err.message}`, false);
  }
}

// ------------------------------------------------------------- orders --

// The label of an order's robot (robot_id), undefined for none.
function robotLabelOf(id) {
  return id === null || id === undefined ? undefined : (S.robotLabels[id] ?? `#${id}`);
}

// `oldest`: an order read from the listing goes behind those the stream
// brought, so that it does not pass for a change.
function noteOrder(id, fields, { oldest = false } = {}) {
  const o = S.orders.get(id) ?? { id, external_id: '', state: 'queued', robot: null };
  for (const [k, v] of Object.entries(fields)) if (v !== undefined && v !== '') o[k] = v;
  S.orders.delete(id);
  if (oldest) S.orders = new Map([[id, o], ...S.orders]);
  else S.orders.set(id, o);  // newest last
  while (S.orders.size > ORDER_LIST_SIZE) S.orders.delete(S.orders.keys().next().value);
  scheduleOrders();
}

let ordersPending = false;
function scheduleOrders() {
  if (ordersPending) return;
  ordersPending = true;
  setTimeout(() => { ordersPending = false; renderOrders(); }, 250);
}

function renderOrders() {
  const q = document.getElementById('order-q').value.trim().toLowerCase();
  const rows = [];
  const all = [...S.orders.values()].reverse();
  for (const o of all) {
    if (q && String(o.id) !== q && !o.external_id.toLowerCase().includes(q)) continue;
    rows.push(o);
    if (rows.length >= 60) break;
  }
  // Rows are kept per order and updated in place (see renderRobot).
  const keep = new Map();
  const trs = rows.map((o) => {
    let tr = S.orderRows.get(o.id);
    if (!tr) {
      const id = o.id;
      tr = h('tr', { 'data-order': String(id) },
        h('td', {}, h('button', { type: 'button', class: 'plain', text: String(id), onclick: () => showOrder(id) })),
        h('td'), h('td', { class: 'state' }), h('td'));
    }
    tr.className = o.id === S.selectedOrder ? 'sel' : '';
    tr.dataset.state = o.state;
    const cells = tr.children;
    // A packed order that lacks lines says so: it shipped short.
    const state = o.short > 0 ? `${o.state}, ${o.short} short` : o.state;
    for (const [i, text] of [[1, o.external_id], [2, state], [3, o.robot ?? '–']]) {
      if (cells[i].textContent !== text) cells[i].textContent = text;
    }
    keep.set(o.id, tr);
    return tr;
  });
  S.orderRows = keep;
  if (!trs.length) {
    trs.push(h('tr', { class: 'empty' }, h('td', { colspan: '4', text: q
      ? `No order on this list matches "${q}": Find asks the server by id or WMS number.`
      : 'No open orders.' })));
  }
  replaceIfChanged(document.getElementById('order-rows'), trs);
  document.getElementById('order-rows').dataset.count = String(S.orders.size);
}

// By id (digits) or by the WMS's number, asked of the server: the list
// holds only open orders and those that changed since the page loaded.
async function searchOrder(e) {
  e.preventDefault();
  const q = document.getElementById('order-q').value.trim();
  const box = document.getElementById('order-detail');
  if (!q) return renderOrders();
  try {
    let id = null;
    const page = await api('GET', `/v1/orders?external_id=${encodeURIComponent(q)}`);
    if (page.orders.length) id = page.orders[0].order_id;
    else if (/^\d+$/.test(q)) id = Number(q);
    if (id === null) {
      box.replaceChildren(h('p', { class: 'message error', role: 'alert', text: `No order has the WMS number "${q}".` }));
      return;
    }
    await showOrder(id);
  } catch (err) {
    box.replaceChildren(h('p', { class: 'message error', role: 'alert', text: err.message }));
  }
}

async function showOrder(id) {
  S.selectedOrder = id;
  await refreshSelectedOrder();
  renderOrders();
}

async function refreshSelectedOrder() {
  if (S.selectedOrder === null || S.cancelAsked === S.selectedOrder) return;
  const box = document.getElementById('order-detail');
  let o;
  try {
    o = await api('GET', `/v1/orders/${S.selectedOrder}`);
  } catch (err) {
    box.replaceChildren(h('p', { class: 'message error', role: 'alert', text: err.message }));
    return;
  }
  // A cancel asked for while this was on its way: its question stays.
  if (S.cancelAsked === S.selectedOrder) return;
  noteOrder(o.order_id, { external_id: o.external_id, state: o.state,
    robot: robotLabelOf(o.robot_id) });
  const existing = box.querySelector('.message');
  const note = existing?.dataset.keep ? existing.textContent : '';
  box.replaceChildren(
    h('h2', { text: `Order ${o.order_id} (${o.external_id}): ${heldUntil(o) ? `queued, held until ${heldUntil(o)}` : o.state}` }),
    h('table', { id: 'order-lines' },
      h('thead', {}, h('tr', {}, ['SKU', 'Qty', 'Picked', 'State', 'Short reason'].map((t) => h('th', { scope: 'col', text: t })))),
      h('tbody', {}, o.lines.map((l) => h('tr', { 'data-state': l.state },
        h('td', { text: l.sku }), h('td', { class: 'num', text: String(l.quantity) }),
        h('td', { class: 'num', text: String(l.picked_quantity) }), h('td', { text: l.state }),
        h('td', { text: l.short_reason || '' }))))),
    h('button', { type: 'button', class: 'warn', id: 'order-cancel', text: 'Cancel order…', disabled: !cancellable(o), onclick: () => askCancel(o) }),
    h('p', { class: 'message', role: 'status', 'data-keep': note ? '1' : undefined, text: note }));
}

// A queued order whose release time (release_at, site time) is still to
// come: the order server does not have it yet.
function heldUntil(o) {
  if (o.state !== 'queued' || !o.release_at) return null;
  const at = Date.parse(o.release_at);
  if (!(at > siteNow())) return null;
  return `${new Date(at).toISOString().slice(0, 16).replace('T', ' ')} UTC`;
}

// The server's rule (POST /v1/orders/{id}/cancel): queued and no robot's, or
// held by a robot out of service, which may never come back: offline, or
// charging (a robot out for a critical charge shows so; one charging between
// order sets holds nothing, and the server's 409 says so).
function cancellable(o) {
  if (o.state === 'packed' || o.state === 'cancelled') return false;
  const holder = o.robot_id === null || o.robot_id === undefined ? undefined : S.robots.find((r) => r.robot_id === o.robot_id);
  if (holder) return holder.state === 'offline' || holder.state === 'charging';
  return o.state === 'queued';
}

// A cancel cannot be undone: the first click asks, a second within 6 s does it.
function askCancel(o) {
  const box = document.getElementById('order-detail');
  const button = document.getElementById('order-cancel');
  button.replaceWith(h('span', { class: 'row', id: 'order-cancel-confirm' },
    h('button', { type: 'button', class: 'warn', id: 'order-cancel-yes', text: `Yes, cancel order ${o.order_id} (${o.external_id})`, onclick: () => cancelOrder(o.order_id) }),
    h('button', { type: 'button', class: 'plain', id: 'order-cancel-no', text: 'Keep it', onclick: () => { clearCancelAsk(); refreshSelectedOrder(); } })));
  clearCancelAsk();
  S.cancelAsked = o.order_id;
  S.cancelTimer = setTimeout(() => { clearCancelAsk(); refreshSelectedOrder(); }, 6000);
  box.querySelector('#order-cancel-yes')?.focus();
}

function clearCancelAsk() {
  if (S.cancelTimer) clearTimeout(S.cancelTimer);
  S.cancelTimer = null;
  S.cancelAsked = null;
}

async function cancelOrder(id) {
  const box = document.getElementById('order-detail');
  clearCancelAsk();
  try {
    await api('POST', `/v1/orders/${id}/cancel`);
    logChange(`Cancelled order ${id}`);
    await refreshSelectedOrder();
    const msg = box.querySelector('.message');
    msg.textContent = `Order ${id} cancelled.`;
    msg.className = 'message ok';
    msg.dataset.keep = '1';
  } catch (err) {
    const msg = box.querySelector('.message');
    msg.textContent = `Not cancelled: ${err.message}`;
    msg.className = 'message error';
    msg.dataset.keep = '1';
  }
}

window.__fleetpickDashboard = {
  frames: () => S.frames,
  snapshots: () => S.snapshots,
  robots: () => S.robots,
  kpis: () => S.kpis,
  orders: () => [...S.orders.values()],
  streamBytes: () => S.stream?.bytes() ?? 0,
  skips: () => S.skipCount,
  select: (id) => selectRobot(id),
};

if (savedToken()) {
  api('GET', '/v1/site').then(start, () => {
    forgetToken();
    tokenForm(app, 'fleetpick dashboard', 'Sign in with a viewer or admin token.', start);
  });
} else {
  tokenForm(app, 'fleetpick dashboard', 'Sign in with a viewer or admin token.', start);
}
