// The page for kind "compare": several policies over paired replications.
import {
  axisDefaults, axisLabel, chartCard, formatValue, h, headlineKeys, later, makeChart, metaFor,
  noData, OKABE_ITO, present, unitSuffix,
} from './charts.js';
import { paramsSection } from './sections.js';

const scaleFor = (unit) => (unit === 'share' ? 100 : 1);

export function renderCompare(root, data) {
  const policies = data.policies ?? [];
  if (data.skip_verdict) root.append(skipVerdict(data.skip_verdict));
  root.append(policyLegend(data, policies));
  root.append(kpiBars(data, policies));
  root.append(cdfOverlay(data, policies));
  root.append(diffTable(data, policies));
  root.append(paramsSection(data, { wide: true }));
}

// The answer the page is for, first: whether skipping pays on this site
// (sim::skip_verdict; its text carries the figures and what bounds them).
const ANSWERS = {
  pays: 'Yes',
  trade_off: 'It depends',
  costs: 'No',
  no_clear_difference: 'No clear difference',
  cannot_tell: 'Cannot tell',
};
function skipVerdict(verdict) {
  const answer = ANSWERS[verdict.answer] ?? verdict.answer;
  return h('section', { class: `card verdict-card ${verdict.answer}`, id: 'skip-verdict' },
    h('h2', {}, 'Does skipping pay here? ', h('span', { class: 'answer', text: answer })),
    h('p', { text: verdict.text ?? '' }),
    verdict.notes?.length ? h('ul', { class: 'notes' }, verdict.notes.map((n) => h('li', { text: n }))) : null,
    verdict.command ? h('pre', { class: 'command' }, h('code', { text: verdict.command })) : null);
}

function colourOf(i) {
  return OKABE_ITO[i % OKABE_ITO.length];
}
// Past the palette's 8 colours a policy keeps its colour's turn but is
// hatched (bars, swatches), so that no two policies look alike.
const hatched = (i) => i >= OKABE_ITO.length;
function decalOf(i) {
  return hatched(i)
    ? { symbol: 'rect', symbolSize: 1, dashArrayX: [1, 0], dashArrayY: [3, 3], rotation: Math.PI / 4, color: 'rgba(255,255,255,0.75)' }
    : undefined;
}
function swatchStyle(i) {
  const c = colourOf(i);
  return hatched(i)
    ? `background:repeating-linear-gradient(45deg, ${c} 0 3px, #fff 3px 5px); border: 1px solid ${c}`
    : `background:${c}`;
}

function policyLegend(data, policies) {
  const list = h('ul', { class: 'policies' }, policies.map((p, i) => h('li', {},
    h('span', { class: 'swatch', style: swatchStyle(i) }),
    h('b', { text: p.name }), p.name === data.baseline ? ' (baseline)' : '',
    p.description ? ` — ${p.description}` : '')));
  const n = present(data.replications) ? `${data.replications} paired replications` : 'replications';
  return h('section', { class: 'card' }, h('h2', { text: 'Policies' }),
    h('p', { class: 'sub', text: `Means over ${n}; error bars and ± values are 95 % confidence intervals.` }), list);
}

function kpiBars(data, policies) {
  const keys = headlineKeys(data).filter((k) => policies.some((p) => present(p.kpis?.[k])));
  const grid = h('div', { class: 'small-multiples', id: 'compare-kpis', 'data-points': String(keys.length) });
  const card = h('section', { class: 'card' }, h('h2', { text: 'Key figures by policy' }), grid);
  if (!keys.length) {
    noData(grid);
    return card;
  }
  for (const key of keys) {
    const m = metaFor(data, key);
    const box = h('div', { class: 'fp-chart small', id: `chart-kpi-${key}`, 'data-points': '0' });
    grid.append(h('div', { class: 'multiple' },
      h('h3', { text: m.judged === false ? m.label : `${m.label} ${m.higher_is_better ? '(higher is better)' : '(lower is better)'}` }), box));
    later(() => {
      const k = scaleFor(m.unit);
      const names = policies.map((p) => p.name);
      const bars = policies.map((p, i) => ({
        value: present(p.kpis?.[key]?.mean) ? p.kpis[key].mean * k : null,
        itemStyle: { color: colourOf(i), decal: decalOf(i) },
      }));
      const errs = policies.map((p, i) => {
        const v = p.kpis?.[key];
        return present(v?.mean) ? [i, (v.mean - (v.ci95 ?? 0)) * k, (v.mean + (v.ci95 ?? 0)) * k] : [i, null, null];
      });
      // Many policies: slanted names so that they do not run into each other.
      const many = policies.length > 3;
      if (many) box.classList.add('tall');
      makeChart(box, {
        grid: { left: 62, right: 12, top: 14, bottom: many ? 86 : 34 },
        tooltip: {
          trigger: 'item',
          formatter: (p) => {
            const v = policies[p.dataIndex].kpis?.[key];
            return `${names[p.dataIndex]}: ${formatValue(v?.mean, m.unit)} ± ${formatValue(v?.ci95, m.unit, { noUnit: true })}`;
          },
        },
        xAxis: axisDefaults('', { type: 'category', data: names, axisLabel: { interval: 0, fontSize: 11, color: '#1b1f24', rotate: many ? 40 : 0 } }),
        yAxis: axisDefaults(axisLabel(m.label, m.unit), {
          // Every KPI is >= 0: an interval that reaches below is cut at 0,
          // not an axis down to -30 skips.
          type: 'value', nameGap: 44, nameTextStyle: { fontSize: 11 }, min: 0, max: m.unit === 'share' ? 100 : undefined,
        }),
        series: [
          { type: 'bar', name: m.label, data: bars, barMaxWidth: 48 },
          {
            type: 'custom', name: '95 % CI', data: errs, z: 10, silent: true, clip: true, encode: { x: 0, y: [1, 2] },
            renderItem: (params, api) => {
              if (api.value(1) === null || Number.isNaN(api.value(1))) return null;
              const lo = api.coord([api.value(0), api.value(1)]);
              const hi = api.coord([api.value(0), api.value(2)]);
              const w = Math.min(14, api.size([1, 0])[0] * 0.2);
              const style = { stroke: '#000', lineWidth: 1.5 };
              return {
                type: 'group',
                children: [
                  { type: 'line', shape: { x1: lo[0], y1: lo[1], x2: hi[0], y2: hi[1] }, style },
                  { type: 'line', shape: { x1: lo[0] - w / 2, y1: lo[1], x2: lo[0] + w / 2, y2: lo[1] }, style },
                  { type: 'line', shape: { x1: hi[0] - w / 2, y1: hi[1], x2: hi[0] + w / 2, y2: hi[1] }, style },
                ],
              };
            },
          },
        ],
      });
      // Points are the bars; the error bars belong to them.
      box.dataset.points = String(bars.filter((b) => present(b.value)).length);
    });
  }
  return card;
}

function cdfOverlay(data, policies) {
  const { card, box } = chartCard('chart-cdf-overlay', 'Dwell time, cumulative, by policy',
    'Share of visits that waited at most the given time (pooled over replications).');
  const withCdf = policies.filter((p) => p.dwell_cdf?.length);
  if (!withCdf.length) {
    noData(box);
    return card;
  }
  // The legend wraps over rows with many policies: the plot starts below it.
  const legendRows = Math.ceil(policies.length / 5);
  later(() => makeChart(box, {
    grid: { left: 64, right: 20, top: 24 + 20 * legendRows, bottom: 50 },
    legend: { top: 4, textStyle: { fontSize: 11 } },
    tooltip: { trigger: 'axis', valueFormatter: (v) => `${v.toFixed(1)} %` },
    xAxis: axisDefaults('Dwell time (s)', { type: 'value', min: 0, nameGap: 28 }),
    yAxis: axisDefaults('Share of visits (%)', { type: 'value', min: 0, max: 100, nameGap: 40 }),
    series: policies.map((p, i) => ({
      type: 'line', name: p.name, step: 'end', showSymbol: false, color: colourOf(i),
      // Colour and dash together tell the 12 curves apart: the dash turns
      // over with each pass through the palette.
      lineStyle: { width: 2, type: ['solid', 'dashed', 'dotted'][Math.floor(i / OKABE_ITO.length) % 3] },
      data: (p.dwell_cdf ?? []).map(([s, q]) => [s, q * 100]),
    })),
  }));
  return card;
}

// Better / worse is judged from higher_is_better and shown as text (▲ ▼ and
// words), not by colour alone; "no clear difference" when the CI spans 0.
function verdict(diff, meta, replications) {
  // One replication has no interval: a "+1 ± 0" is no evidence either way.
  if (!present(diff?.mean) || !present(diff?.ci95) || (present(replications) && replications < 2)) return { cls: '', word: '' };
  if (Math.abs(diff.mean) <= diff.ci95 || diff.mean === 0) return { cls: 'same', word: 'no clear difference' };
  if (meta.judged === false) return { cls: 'neutral', word: diff.mean > 0 ? '▲ higher' : '▼ lower' };
  const better = (diff.mean > 0) === Boolean(meta.higher_is_better);
  return better ? { cls: 'better', word: '▲ better' } : { cls: 'worse', word: '▼ worse' };
}

function diffTable(data, policies) {
  const baseline = policies.find((p) => p.name === data.baseline) ?? policies[0];
  const others = policies.filter((p) => p !== baseline);
  const metaKeys = (data.kpi_meta ?? []).map((m) => m.key);
  const keys = (metaKeys.length ? metaKeys : Object.keys(baseline?.kpis ?? {}))
    .filter((k) => policies.some((p) => present(p.kpis?.[k])));
  let cells = 0;
  // One replication has no interval: "± 0" would claim a certainty it has not.
  const single = present(data.replications) && data.replications < 2;
  const rows = keys.map((key) => {
    const m = metaFor(data, key);
    const base = baseline?.kpis?.[key];
    return h('tr', {},
      h('th', { text: m.label }),
      h('td', { class: 'num', text: `${formatValue(base?.mean, m.unit)}` }),
      others.map((p) => {
        const d = p.diff_vs_baseline?.[key];
        const v = verdict(d, m, data.replications);
        if (present(d?.mean)) cells++;
        const rel = present(d?.mean) && present(base?.mean) && base.mean !== 0 && m.unit !== 'share'
          ? ` (${d.mean > 0 ? '+' : ''}${((d.mean / base.mean) * 100).toFixed(1)} %)` : '';
        const pp = m.unit === 'share' ? ' pp' : unitSuffix(m.unit);
        return h('td', { class: `num diff ${v.cls}` },
          h('span', { class: 'value', text: present(d?.mean)
            ? `${formatValue(d.mean, m.unit, { signed: true, noUnit: true })}${single ? '' : ` ± ${formatValue(d.ci95, m.unit, { noUnit: true })}`}${pp}`
            : '–' }),
          h('span', { class: 'verdict', text: [rel.trim(), v.word].filter(Boolean).join(' ') }));
      }));
  });
  const table = h('table', { class: 'diff-table', id: 'diff-table' },
    h('thead', {}, h('tr', {}, h('th', { text: 'Figure' }),
      h('th', { class: 'num', text: `${baseline?.name ?? 'baseline'} (baseline)` }),
      others.map((p) => h('th', { class: 'num', text: `${p.name} − baseline` })))),
    h('tbody', {}, rows));
  table.dataset.points = String(cells);
  return h('section', { class: 'card' }, h('h2', { text: 'Differences from the baseline' }),
    h('p', { class: 'sub', text: `Mean difference ± 95 % CI over paired replications (common random numbers); relative change in brackets; pp = percentage points.${data.skip_verdict ? ' Each mark holds for its comparison alone; the verdict at the top counts a difference only if it holds for all of them at once and is at least 1 %.' : ''}` }),
    h('div', { class: 'scroll' }, table));
}
