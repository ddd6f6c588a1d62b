// Shared chart plumbing: the ECharts build we ship (only the parts we use, so
// the bundle stays small), the colour-blind-safe palettes, number formatting
// by unit, and the data-points bookkeeping the browser test reads.
import * as echarts from 'echarts/core';
import { BarChart, CustomChart, LineChart, ScatterChart } from 'echarts/charts';
import {
  GraphicComponent,
  GridComponent,
  LegendComponent,
  MarkLineComponent,
  TooltipComponent,
  VisualMapComponent,
} from 'echarts/components';
import { LabelLayout } from 'echarts/features';
import { CanvasRenderer } from 'echarts/renderers';

echarts.use([
  BarChart, CustomChart, LineChart, ScatterChart, GraphicComponent, GridComponent,
  LegendComponent, MarkLineComponent, TooltipComponent, VisualMapComponent, CanvasRenderer, LabelLayout,
]);

export { echarts };

// Okabe & Ito (2008): eight colours distinguishable with the common colour
// vision deficiencies. Order chosen so the first few contrast most.
export const OKABE_ITO = [
  '#0072B2', '#E69F00', '#009E73', '#CC79A7', '#56B4E9', '#D55E00', '#F0E442', '#000000',
];
// viridis, 9 stops: perceptually uniform and monotone in lightness, so it also
// reads in greyscale.
export const VIRIDIS = [
  '#440154', '#472d7b', '#3b528b', '#2c728e', '#21918c', '#28ae80', '#5ec962', '#addc30', '#fde725',
];
export const FONT = 'system-ui, -apple-system, "Segoe UI", "DejaVu Sans", Arial, sans-serif';
export const TEXT = '#1b1f24';
export const MUTED = '#57606a';

// Units as used in kpi_meta (docs/report-data.md): "1/h", "s", "count",
// "share" (a fraction shown as %), "m", or free text.
export function formatValue(value, unit, opts = {}) {
  if (value === null || value === undefined || Number.isNaN(value)) return '–';
  const signed = opts.signed && value > 0 ? '+' : '';
  if (unit === 'share') return `${signed}${fmt(value * 100, 1)}${opts.noUnit ? '' : ' %'}`;
  const digits = Number.isInteger(value) ? 0
    : Math.abs(value) >= 100 ? 0 : Math.abs(value) >= 10 ? 1 : 2;
  const u = opts.noUnit ? '' : unitSuffix(unit);
  return `${signed}${fmt(value, digits)}${u}`;
}

export function unitSuffix(unit) {
  if (!unit || unit === 'count') return '';
  if (unit === 'share') return ' %';
  return ` ${unit}`;
}

// The axis label for a quantity: "Mean dwell (s)", "Robot utilisation (%)".
export function axisLabel(label, unit) {
  if (!unit || unit === 'count') return label;
  return `${label} (${unit === 'share' ? '%' : unit})`;
}

export function fmt(value, digits) {
  return value.toLocaleString('en-US', { minimumFractionDigits: digits, maximumFractionDigits: digits });
}

export function axisDefaults(name, extra = {}) {
  return {
    name,
    nameLocation: 'middle',
    nameTextStyle: { color: TEXT, fontSize: 12, fontWeight: 500 },
    axisLabel: { color: MUTED, fontSize: 11 },
    axisLine: { lineStyle: { color: '#8c959f' } },
    splitLine: { lineStyle: { color: '#eaeef2' } },
    ...extra,
  };
}

// Every chart: canvas renderer (fast for thousands of points), no animation
// (the page is a document; screenshots and the ready flag see the final state).
export function makeChart(el, option) {
  const chart = echarts.init(el, null, { renderer: 'canvas' });
  chart.setOption({
    animation: false,
    color: OKABE_ITO,
    textStyle: { fontFamily: FONT, color: TEXT },
    ...option,
  });
  el.dataset.points = String(renderedPoints(chart));
  // The ids we gave the series, for the browser test (only charts that give
  // every series one).
  const ids = [].concat(option.series ?? []).map((s) => s.id);
  if (ids.length && ids.every((id) => typeof id === 'string')) el.dataset.series = ids.join(' ');
  // How each step series is drawn, for the browser test: an interval's value
  // holds from its own start ('end': the step comes at the next point).
  const stepped = [].concat(option.series ?? []).filter((s) => s.step).map((s) => s.step);
  if (stepped.length) el.dataset.steps = stepped.join(' ');
  charts.push(chart);
  return chart;
}

// Counts the data items ECharts actually holds in its series models (not what
// we passed in), so the browser test sees what was drawn.
export function renderedPoints(chart, seriesFilter = () => true) {
  let n = 0;
  chart.getModel().eachSeries((s) => {
    if (seriesFilter(s)) n += s.getData().count();
  });
  return n;
}

const charts = [];
export function registerChart(chart) {
  charts.push(chart);
}
export function resizeAll() {
  for (const c of charts) c.resize();
}

// DOM helpers (no framework: the page is small and static).
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') el.className = v;
    else if (k === 'text') el.textContent = v;
    else el.setAttribute(k, v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

// A titled card with a chart container. `id` is stable: the browser test and
// any CSS refer to it.
export function chartCard(id, title, subtitle, cls = '') {
  const box = h('div', { class: `fp-chart ${cls}`, id, 'data-points': '0' });
  const card = h('section', { class: 'card' }, h('h2', { text: title }),
    subtitle ? h('p', { class: 'sub', text: subtitle }) : null, box);
  return { card, box };
}

export function noData(box, message = 'No data in this report.') {
  box.classList.add('empty');
  box.textContent = message;
  box.dataset.points = '0';
}

// Missing and null mean the same (docs/report-data.md).
export const present = (v) => v !== undefined && v !== null;
export const kpiMetaMap = (data) => new Map((data.kpi_meta ?? []).map((m) => [m.key, m]));

export const DEFAULT_HEADLINE = [
  'units_per_hour', 'lines_per_hour', 'orders_per_hour', 'dwell_mean_s', 'dwell_p95_s', 'skips',
  'robot_utilisation', 'picker_utilisation',
];
export function headlineKeys(data) {
  const meta = data.kpi_meta ?? [];
  const flagged = meta.filter((m) => m.headline).map((m) => m.key);
  return flagged.length ? flagged : DEFAULT_HEADLINE;
}
export function metaFor(data, key) {
  return kpiMetaMap(data).get(key) ?? { key, label: key.replaceAll('_', ' '), unit: '', higher_is_better: true };
}

// Charts need their containers laid out, so sections first build the DOM and
// register their drawing here; the page draws everything once the DOM is in
// place (build, then draw).
const pending = [];
export function later(draw, name = `chart-${pending.length}`) {
  pending.push([name, draw]);
}
// Draws everything registered with later(); returns how long each took (ms),
// which the page publishes for the browser test's timing report.
export function drawPending() {
  const timings = {};
  while (pending.length) {
    const [name, draw] = pending.shift();
    const t0 = performance.now();
    draw();
    timings[name] = Math.round(performance.now() - t0);
  }
  return timings;
}
