// The page for kind "sweep": response curves of every KPI against each swept
// key, with 95 % CI error bars, the best point and a table of all points.
// With two or more keys swept, each chart draws one curve per value of
// another key; any further keys are held at the best point's values.
import {
  axisDefaults, axisLabel, formatValue, h, headlineKeys, later, makeChart, metaFor, noData, OKABE_ITO,
  present,
} from './charts.js';
import { paramsSection } from './sections.js';

const scaleFor = (unit) => (unit === 'share' ? 100 : 1);

export function renderSweep(root, data) {
  const axes = data.axes ?? [];
  const points = data.points ?? [];
  root.append(bestSection(data, axes, points));
  axes.forEach((axis, i) => root.append(curvesSection(data, axes, points, i)));
  root.append(pointsTable(data, axes, points));
  root.append(paramsSection(data, { wide: true }));
}

function pointLabel(axes, point) {
  return axes.map((a) => `${a.key}=${point?.values?.[a.key] ?? '?'}`).join(', ');
}

// The share of a point's runs that fell behind their demand (kpi keeps_up:
// the share that kept up).
function behindShare(point) {
  const kept = point?.kpis?.keeps_up?.mean;
  return present(kept) && kept < 1 ? 1 - kept : 0;
}

function bestSection(data, axes, points) {
  const best = data.best ?? {};
  const key = data.objective?.kpi;
  const m = metaFor(data, key);
  const bp = points[best.point];
  const v = bp?.kpis?.[key];
  const lines = [];
  if (bp) {
    lines.push(h('p', {}, h('b', { text: 'Best point: ' }), pointLabel(axes, bp),
      ` — ${m.label} ${formatValue(v?.mean, m.unit)} ± ${formatValue(v?.ci95, m.unit, { noUnit: true })}`));
  }
  const ru = points[best.runner_up];
  if (ru) {
    const d = best.diff ?? {};
    lines.push(h('p', {}, h('b', { text: 'Runner-up: ' }), pointLabel(axes, ru),
      ` — paired difference ${formatValue(d.mean, m.unit, { signed: true })} ± ${formatValue(d.ci95, m.unit, { noUnit: true })}: `,
      h('b', { text: best.significant ? 'significant at 95 %' : 'not significant at 95 % (the two may be equally good)' })));
  }
  // Sound points (kept up, chargers kept up) are ranked first, so a best
  // that falls behind may beside points that keep up but drain their
  // chargers: the warning is for when every point falls behind.
  if (bp && points.length && points.every((p) => behindShare(p) > 0)) {
    lines.push(h('p', { class: 'warning', id: 'sweep-all-behind', text:
      `Every point falls behind its demand (the best in ${(behindShare(bp) * 100).toFixed(0)} % of runs): more orders wait for a robot at the end than the fleet carries, so these rates are what the site manages, not what was asked of it. Add robots or pickers (fleetpick size) before reading a best point here.` }));
  }
  const box = h('div', { id: 'sweep-best', 'data-points': bp ? '1' : '0' }, lines);
  const n = present(data.replications) ? `${data.replications} replications per point` : 'replications';
  return h('section', { class: 'card' }, h('h2', { text: 'Best point' }),
    h('p', { class: 'sub', text: `Objective: ${data.objective?.direction === 'min' ? 'minimise' : 'maximise'} ${m.label}. ${n}, common random numbers; ± values are 95 % confidence intervals.` }),
    box);
}

// For the chart against axes[i]: the series key (another axis, or none) and
// the points of each series, in the order of axes[i].values.
function seriesFor(axes, points, i, best) {
  const other = axes.findIndex((_, j) => j !== i);
  const fixed = axes.filter((_, j) => j !== i && j !== other);
  const bestPoint = points[best?.point] ?? points[0];
  const matchesFixed = (p) => fixed.every((a) => p.values?.[a.key] === bestPoint?.values?.[a.key]);
  const groups = other < 0 ? [null] : axes[other].values;
  return groups.map((g) => ({
    name: other < 0 ? axes[i].key : `${axes[other].key}=${g}`,
    points: axes[i].values.map((x) => points.find((p) => p.values?.[axes[i].key] === x
      && (other < 0 || p.values?.[axes[other].key] === g) && matchesFixed(p)) ?? null),
  }));
}

function curvesSection(data, axes, points, i) {
  const axis = axes[i];
  const numeric = (axis.numeric ?? []).length === axis.values.length && axis.numeric.every((x) => present(x));
  const withData = (k) => points.some((p) => present(p.kpis?.[k]?.mean));
  const all = (data.kpi_meta ?? []).map((m) => m.key).filter(withData);
  // The headline KPIs as small multiples, every KPI in the chooser below:
  // fifty-odd charts would make the page slow to open.
  const keys = headlineKeys(data).filter(withData);
  const grid = h('div', { class: 'small-multiples', id: `sweep-curves-${i}`, 'data-points': String(keys.length) });
  const others = axes.filter((_, j) => j !== i);
  const sub = others.length === 0 ? 'Mean ± 95 % CI at each value.'
    : `One curve per value of ${others[0].key}${others.length > 1 ? `; ${others.slice(1).map((a) => a.key).join(', ')} at the best point's values` : ''}. Mean ± 95 % CI.`;
  const series = seriesFor(axes, points, i, data.best);
  const select = h('select', { id: `sweep-select-${i}`, 'aria-label': `KPI against ${axis.key}` },
    all.map((k) => h('option', { value: k, text: metaFor(data, k).label })));
  const anyBox = h('div', { class: 'fp-chart', id: `chart-sweep-${i}-any`, 'data-points': '0' });
  const card = h('section', { class: 'card' }, h('h2', { text: `Response to ${axis.key}` }),
    h('p', { class: 'sub', text: sub }), grid,
    h('p', {}, h('label', { for: select.id, text: 'Any KPI: ' }), select), anyBox);
  if (!keys.length) {
    noData(grid);
    noData(anyBox);
    return card;
  }
  later(() => {
    let chart = drawCurve(anyBox, axis, numeric, metaFor(data, select.value), select.value, series);
    select.addEventListener('change', () => {
      chart.dispose();
      chart = drawCurve(anyBox, axis, numeric, metaFor(data, select.value), select.value, series);
    });
  }, `sweep-${i}-any`);
  for (const key of keys) {
    const m = metaFor(data, key);
    const box = h('div', { class: 'fp-chart small', id: `chart-sweep-${i}-${key}`, 'data-points': '0' });
    grid.append(h('div', { class: 'multiple' },
      h('h3', { text: m.judged === false ? m.label : `${m.label} ${m.higher_is_better ? '(higher is better)' : '(lower is better)'}` }), box));
    later(() => drawCurve(box, axis, numeric, m, key, series), `sweep-${i}-${key}`);
  }
  return card;
}

function drawCurve(box, axis, numeric, m, key, series) {
  const k = scaleFor(m.unit);
  const xOf = (j) => (numeric ? axis.numeric[j] : axis.values[j]);
  const lines = series.map((s, si) => ({
    type: 'line', name: s.name, color: OKABE_ITO[si % OKABE_ITO.length], symbolSize: 6,
    lineStyle: { width: 2, type: ['solid', 'dashed', 'dotted'][si % 3] },
    data: s.points.map((p, j) => (present(p?.kpis?.[key]?.mean) ? [xOf(j), p.kpis[key].mean * k] : null))
      .filter(Boolean),
  }));
  const errs = series.map((s, si) => ({
    type: 'custom', name: `${s.name} 95 % CI`, silent: true, z: 10, encode: { x: 0, y: [1, 2] },
    // Every KPI is >= 0 and a share (but the charger load) <= 100 %: an
    // interval is cut there, so that the axis does not run to -10 s or 101 %.
    data: s.points.map((p, j) => {
      const v = p?.kpis?.[key];
      if (!present(v?.mean)) return null;
      const top = m.unit === 'share' && key !== 'charger_load' ? 100 : Infinity;
      return [xOf(j), Math.max(0, (v.mean - (v.ci95 ?? 0)) * k), Math.min(top, (v.mean + (v.ci95 ?? 0)) * k)];
    }).filter(Boolean),
    renderItem: (params, api) => {
      const lo = api.coord([api.value(0), api.value(1)]);
      const hi = api.coord([api.value(0), api.value(2)]);
      const style = { stroke: OKABE_ITO[si % OKABE_ITO.length], lineWidth: 1.2 };
      return {
        type: 'group',
        children: [
          { type: 'line', shape: { x1: lo[0], y1: lo[1], x2: hi[0], y2: hi[1] }, style },
          { type: 'line', shape: { x1: lo[0] - 4, y1: lo[1], x2: lo[0] + 4, y2: lo[1] }, style },
          { type: 'line', shape: { x1: hi[0] - 4, y1: hi[1], x2: hi[0] + 4, y2: hi[1] }, style },
        ],
      };
    },
  }));
  const chart = makeChart(box, {
    grid: { left: 62, right: 12, top: series.length > 1 ? 34 : 14, bottom: 40 },
    legend: series.length > 1 ? { top: 0, type: 'scroll', textStyle: { fontSize: 10 }, data: lines.map((l) => l.name) } : undefined,
    tooltip: { trigger: 'item' },
    xAxis: axisDefaults(axis.key, numeric ? { type: 'value', scale: true, nameGap: 26 }
      : { type: 'category', data: axis.values, nameGap: 26 }),
    yAxis: axisDefaults(axisLabel(m.label, m.unit), { type: 'value', scale: true, nameGap: 46, nameTextStyle: { fontSize: 11 } }),
    series: [...lines, ...errs],
  });
  // The points are the curves' markers; the error bars belong to them.
  let n = 0;
  chart.getModel().eachSeries((s) => {
    if (s.subType === 'line') n += s.getData().count();
  });
  box.dataset.points = String(n);
  return chart;
}

function pointsTable(data, axes, points) {
  const key = data.objective?.kpi;
  const m = metaFor(data, key);
  const rows = points.map((p, i) => {
    const v = p.kpis?.[key];
    const behind = behindShare(p);
    const rank = i === data.best?.point ? '★ best' : i === data.best?.runner_up ? 'runner-up' : '';
    const note = behind > 0 ? `falls behind its demand in ${(behind * 100).toFixed(0)} % of runs` : '';
    return h('tr', { class: [i === data.best?.point ? 'best' : '', behind > 0 ? 'behind' : ''].filter(Boolean).join(' ') },
      axes.map((a) => h('td', { text: p.values?.[a.key] ?? '' })),
      h('td', { class: 'num', text: `${formatValue(v?.mean, m.unit)} ± ${formatValue(v?.ci95, m.unit, { noUnit: true })}` }),
      h('td', { text: [rank, note].filter(Boolean).join(' · ') }));
  });
  const table = h('table', { class: 'diff-table', id: 'sweep-table', 'data-points': String(points.length) },
    h('thead', {}, h('tr', {}, axes.map((a) => h('th', { text: a.key })), h('th', { class: 'num', text: m.label }), h('th', { text: '' }))),
    h('tbody', {}, rows));
  return h('section', { class: 'card' }, h('h2', { text: 'All points' }),
    h('p', { class: 'sub', text: `${m.label}, mean ± 95 % CI. Every KPI of every replication is in sweep.csv.` }),
    h('div', { class: 'scroll' }, table));
}
