// The page for kind "simulate": one run of the simulator.
import {
  axisDefaults, chartCard, FONT, formatValue, h, headlineKeys, makeChart, metaFor,
  later, noData, OKABE_ITO, present, registerChart,
} from './charts.js';
import { createWarehouseMap } from './map.js';
import { kpiTable, paramsSection } from './sections.js';

const STATES = [
  ['driving', 'Driving', OKABE_ITO[0]],
  ['dwelling', 'Dwelling (waiting)', OKABE_ITO[1]],
  ['served', 'Being served', OKABE_ITO[2]],
  ['station', 'At a station', OKABE_ITO[3]],
  ['idle', 'Idle', '#999999'],
  // Only in runs that have them (docs/report-data.md).
  ['charging', 'Charging', OKABE_ITO[4]],
  ['out_of_service', 'Out of service', OKABE_ITO[5]],
];

const hoursOf = (ts) => ts.t_s.map((t) => +(t / 3600).toFixed(4));
// Interval series drawn as steps: each value holds from t_s[i] to the next
// start, so the last value is repeated at the end of the last interval.
function steps(ts, values, scale = 1) {
  const x = hoursOf(ts);
  const out = (values ?? []).map((v, i) => [x[i], present(v) ? v * scale : null]);
  if (out.length) out.push([+((ts.t_s.at(-1) + ts.interval_s) / 3600).toFixed(4), out.at(-1)[1]]);
  return out;
}
const endHours = (ts) => (ts.t_s.at(-1) + ts.interval_s) / 3600;

export function renderSimulate(root, data) {
  root.append(kpiCards(data));

  const row1 = h('div', { class: 'row two' });
  root.append(row1);
  row1.append(dwellHistogram(data), dwellCdf(data));

  const row2 = h('div', { class: 'row two' });
  root.append(row2);
  row2.append(throughput(data), pickerUtilisation(data));

  root.append(robotStates(data));
  root.append(mapSection(data));
  root.append(kpiTable(data), paramsSection(data));
}

function kpiCards(data) {
  const kpis = data.kpis ?? {};
  const keys = headlineKeys(data).filter((k) => present(kpis[k]));
  const cards = h('div', { class: 'kpi-cards', id: 'kpi-cards', 'data-points': String(keys.length) });
  for (const key of keys) {
    const m = metaFor(data, key);
    cards.append(h('div', { class: 'kpi', 'data-key': key },
      h('div', { class: 'kpi-label', text: m.label }),
      h('div', { class: 'kpi-value', text: formatValue(kpis[key], m.unit, { noUnit: true }) }),
      h('div', { class: 'kpi-unit', text: unitWords(m.unit) })));
  }
  return h('section', { class: 'card' }, h('h2', { text: 'Key figures' }), cards);
}

function unitWords(unit) {
  return { '1/h': 'per hour', s: 'seconds', share: '% of time', count: 'total', m: 'metres' }[unit] ?? unit ?? '';
}

function dwellHistogram(data) {
  const { card, box } = chartCard('chart-dwell-hist', 'Dwell time distribution',
    'How long robots waited at a pick location before a picker served them or they left.');
  const hist = data.dwell?.histogram;
  if (!hist || !hist.counts?.length) {
    noData(box);
    return card;
  }
  later(() => {
    const bars = hist.counts.map((c, i) => [hist.bin_edges_s[i], hist.bin_edges_s[i + 1], c]);
    const k = data.kpis ?? {};
    const marks = [];
    if (present(k.dwell_mean_s)) marks.push({ name: 'mean', xAxis: k.dwell_mean_s });
    if (present(k.dwell_p95_s)) marks.push({ name: 'p95', xAxis: k.dwell_p95_s });
    makeChart(box, {
      grid: { left: 64, right: 20, top: 30, bottom: 50 },
      tooltip: {
        trigger: 'item',
        formatter: (p) => `${p.value[0]}–${p.value[1]} s: ${p.value[2].toLocaleString('en-US')} visits`,
      },
      xAxis: axisDefaults('Dwell time (s)', {
        type: 'value', min: hist.bin_edges_s[0], nameGap: 28,
      }),
      yAxis: axisDefaults('Visits', { type: 'value', nameGap: 48 }),
      series: [{
        type: 'custom', name: 'Visits', data: bars, encode: { x: [0, 1], y: 2 },
        renderItem: (params, api) => {
          const p0 = api.coord([api.value(0), api.value(2)]);
          const p1 = api.coord([api.value(1), 0]);
          return {
            type: 'rect',
            shape: { x: p0[0] + 0.5, y: p0[1], width: Math.max(1, p1[0] - p0[0] - 1), height: p1[1] - p0[1] },
            style: { fill: OKABE_ITO[0] },
          };
        },
        markLine: {
          symbol: 'none', silent: true, data: marks,
          lineStyle: { color: '#000', type: 'dashed', width: 1.2 },
          label: { formatter: (p) => `${p.name} ${p.value.toFixed(1)} s`, fontSize: 11, fontFamily: FONT },
        },
      }],
    });
  });
  return card;
}

function dwellCdf(data) {
  const { card, box } = chartCard('chart-dwell-cdf', 'Dwell time, cumulative',
    'Share of visits that waited at most the given time.');
  const cdf = data.dwell?.cdf;
  if (!cdf?.length) {
    noData(box);
    return card;
  }
  later(() => makeChart(box, {
    grid: { left: 64, right: 20, top: 30, bottom: 50 },
    tooltip: { trigger: 'axis', valueFormatter: (v) => `${v.toFixed(1)} %` },
    xAxis: axisDefaults('Dwell time (s)', { type: 'value', min: 0, nameGap: 28 }),
    yAxis: axisDefaults('Share of visits (%)', { type: 'value', min: 0, max: 100, nameGap: 40 }),
    series: [{
      type: 'line', name: 'CDF', step: 'end', showSymbol: false, lineStyle: { width: 2 },
      data: cdf.map(([s, p]) => [s, p * 100]),
    }],
  }));
  return card;
}

function throughput(data) {
  const { card, box } = chartCard('chart-throughput', 'Throughput over the shift',
    'Completed per interval, as hourly rates.');
  const ts = data.time_series;
  if (!ts?.t_s?.length) {
    noData(box);
    return card;
  }
  later(() => {
    const per = 3600 / ts.interval_s;
    const line = (name, values, axis, color) => ({
      type: 'line', name, yAxisIndex: axis, step: 'end', showSymbol: false, color,
      lineStyle: { width: 2, type: axis ? 'dashed' : 'solid' },
      data: steps(ts, values, per),
    });
    makeChart(box, {
      grid: { left: 64, right: 64, top: 40, bottom: 50 },
      legend: { top: 4, textStyle: { fontSize: 11 } },
      tooltip: { trigger: 'axis', valueFormatter: (v) => `${Math.round(v).toLocaleString('en-US')} /h` },
      xAxis: axisDefaults('Time into shift (h)', { type: 'value', min: 0, max: endHours(ts), nameGap: 28 }),
      yAxis: [
        axisDefaults('Units, lines (per hour)', { type: 'value', nameGap: 46 }),
        axisDefaults('Orders (per hour)', { type: 'value', nameGap: 46, splitLine: { show: false } }),
      ],
      series: [
        line('Units/h', ts.units, 0, OKABE_ITO[0]),
        line('Lines/h', ts.lines, 0, OKABE_ITO[1]),
        line('Orders/h (right axis)', ts.orders, 1, OKABE_ITO[2]),
      ],
    });
  });
  return card;
}

function pickerUtilisation(data) {
  const { card, box } = chartCard('chart-picker-util', 'Picker utilisation over the shift',
    'Share of picker time spent walking or picking.');
  const ts = data.time_series;
  if (!ts?.picker_utilisation?.length) {
    noData(box);
    return card;
  }
  later(() => {
    const overall = data.kpis?.picker_utilisation;
    makeChart(box, {
      grid: { left: 64, right: 20, top: 30, bottom: 50 },
      tooltip: { trigger: 'axis', valueFormatter: (v) => `${v.toFixed(1)} %` },
      xAxis: axisDefaults('Time into shift (h)', { type: 'value', min: 0, max: endHours(ts), nameGap: 28 }),
      yAxis: axisDefaults('Busy share (%)', { type: 'value', min: 0, max: 100, nameGap: 40 }),
      series: [{
        type: 'line', name: 'Picker utilisation', step: 'end', showSymbol: false,
        color: OKABE_ITO[2], areaStyle: { opacity: 0.15 }, lineStyle: { width: 2 },
        data: steps(ts, ts.picker_utilisation, 100),
        markLine: present(overall) ? {
          symbol: 'none', silent: true, data: [{ yAxis: overall * 100, name: 'shift mean' }],
          lineStyle: { color: '#000', type: 'dashed', width: 1.2 },
          label: { position: 'insideEndTop', formatter: (p) => `shift mean ${p.value.toFixed(1)} %`, fontSize: 11 },
        } : undefined,
      }],
    });
  });
  return card;
}

function robotStates(data) {
  const { card, box } = chartCard('chart-robot-states', 'Robot time by state',
    'Share of all robots\u2019 time per interval; the legend gives the share over the whole shift.');
  const rs = data.time_series?.robot_states;
  const ts = data.time_series;
  if (!rs || !ts?.t_s?.length) {
    noData(box);
    return card;
  }
  later(() => {
    const total = data.robot_time ?? {};
    const series = STATES.filter(([key]) => rs[key]?.length).map(([key, label, color]) => ({
      type: 'line', id: key, name: present(total[key]) ? `${label} (${(total[key] * 100).toFixed(1)} %)` : label,
      stack: 'states', step: 'end', showSymbol: false, color, lineStyle: { width: 0 },
      areaStyle: { opacity: 0.9 }, data: steps(ts, rs[key], 100),
    }));
    makeChart(box, {
      grid: { left: 64, right: 20, top: 44, bottom: 50 },
      legend: { top: 4, textStyle: { fontSize: 11 } },
      tooltip: { trigger: 'axis', valueFormatter: (v) => `${v.toFixed(1)} %` },
      xAxis: axisDefaults('Time into shift (h)', { type: 'value', min: 0, max: endHours(ts), nameGap: 28 }),
      yAxis: axisDefaults('Share of robot time (%)', { type: 'value', min: 0, max: 100, nameGap: 40 }),
      series,
    });
  });
  return card;
}

function mapSection(data) {
  const box = h('div', { class: 'fp-chart map', id: 'map', 'data-points': '0', 'data-fiducials': '0' });
  const card = h('section', { class: 'card' },
    h('h2', { text: 'Warehouse map: mean dwell per fiducial' }),
    h('p', { class: 'sub', text: 'Each dot is a fiducial (a floor marker robots stop at), coloured by the mean dwell of visits there; grey dots had no visits. Triangles mark where robots left without being served (size grows with the count).' + (data.traffic ? ' With traffic on, aisles are tinted red by the time robots waited at their mouth (darker = more).' : '') }),
    box);
  if (!data.layout?.bounds) {
    noData(box, 'No layout in this report.');
    return card;
  }
  later(() => {
    const values = (data.fiducial_dwell ?? []).map((f) => ({ fiducial: f.fiducial, value: f.mean_dwell_s, visits: f.visits }));
    const map = createWarehouseMap(box, data.layout, {
      heat: { label: 'Mean dwell', unit: 's', values },
      skips: data.skips ?? [],
      congestion: data.traffic?.aisles ?? [],
    });
    registerChart(map);
  });
  return card;
}

