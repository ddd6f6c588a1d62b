// The warehouse map: a reusable renderer for the layout of docs/report-data.md
// (shelves, aisles, walls, obstacles, stations, fiducials, an optional
// occupancy grid) in warehouse coordinates: metres, y up, equal scale on both
// axes. On top of the layout it draws an optional per-fiducial heat value
// (viridis), skip markers, robot positions and an optional congestion layer
// (traffic.model: zones): each aisle tinted by the time robots waited at its
// mouth, darker red = more.
//
// Used by the HTML report; meant to be reused by the live dashboard, which
// calls update() with fresh values (cheap: only the overlay series change).
//
//   const map = createWarehouseMap(el, layout, {heat: {label, unit, values}})
//   map.update({heat, skips, robots, congestion}); map.resize(); map.dispose();
//   congestion: [{number, corridor: [x0, y0, x1, y1], blocked_s, blocks}]
//
// The container gets data-fiducials (fiducial points drawn) and
// data-heat-fiducials (those with a heat value) for tests.
import { axisDefaults, echarts, FONT, MUTED, TEXT, VIRIDIS } from './charts.js';

const COLORS = {
  shelf: '#b8a98f',
  shelfEdge: '#7d6e55',
  wall: '#3d444d',
  obstacle: '#8c959f',
  aisle: '#f3f5f7',
  grid: '#6e7781',
  fiducial: '#c9ced4',
  skip: '#D55E00',
  congestion: [213, 94, 0],  // rgb; alpha grows with the aisle's blocked time
  robot: '#000000',
  station: { induction: '#0072B2', packing: '#009E73', charging: '#CC79A7' },
};
const STATION_SYMBOL = { induction: 'rect', packing: 'diamond', charging: 'pin' };
// The legend and the colour scale sit in a column right of the map.
const MARGIN = { left: 64, right: 230, top: 16, bottom: 56 };
const SIDE_GAP = 28;

function rectItem(r) {
  return [r[0], r[1], r[2], r[3]];
}

// Rectangles in data coordinates -> canvas rects (y flips because the y axis is up).
function renderRect(fill, stroke, lineWidth = 0) {
  return (params, api) => {
    const p0 = api.coord([api.value(0), api.value(3)]);
    const p1 = api.coord([api.value(2), api.value(1)]);
    const shape = echarts.graphic.clipRectByRect(
      { x: p0[0], y: p0[1], width: p1[0] - p0[0], height: p1[1] - p0[1] },
      { x: params.coordSys.x, y: params.coordSys.y, width: params.coordSys.width, height: params.coordSys.height },
    );
    return shape && {
      type: 'rect',
      shape,
      style: { fill, stroke: lineWidth ? stroke : null, lineWidth },
    };
  };
}

// Occupancy grid runs (row-major from the bottom row, first run free) ->
// one rectangle per blocked run segment within a row.
export function gridRects(grid) {
  const out = [];
  if (!grid || !grid.blocked_runs) return out;
  const { resolution: res, width } = grid;
  const [ox, oy] = grid.origin ?? [0, 0];
  let cell = 0;
  grid.blocked_runs.forEach((len, i) => {
    if (i % 2 === 1) {
      let c = cell;
      let left = len;
      while (left > 0) {
        const row = Math.floor(c / width);
        const col = c % width;
        const take = Math.min(left, width - col);
        out.push([ox + col * res, oy + row * res, ox + (col + take) * res, oy + (row + 1) * res]);
        c += take;
        left -= take;
      }
    }
    cell += len;
  });
  return out;
}

// A round length for the scale bar: about a fifth of the map width.
export function niceLength(target) {
  const p = 10 ** Math.floor(Math.log10(target));
  for (const m of [5, 2, 1]) if (m * p <= target) return m * p;
  return p;
}

// Typical fiducial spacing (m): the median nearest-neighbour distance over a
// sample, so dot sizes can follow the layout's density.
export function typicalSpacing(fiducials) {
  if (fiducials.length < 2) return Infinity;
  const step = Math.max(1, Math.floor(fiducials.length / 300));
  const d = [];
  for (let i = 0; i < fiducials.length; i += step) {
    let best = Infinity;
    const a = fiducials[i];
    for (const b of fiducials) {
      if (b === a) continue;
      const dd = (a.x - b.x) ** 2 + (a.y - b.y) ** 2;
      if (dd > 0 && dd < best) best = dd;
    }
    if (best < Infinity) d.push(Math.sqrt(best));
  }
  d.sort((x, y) => x - y);
  return d.length ? d[Math.floor(d.length / 2)] : Infinity;
}

export function createWarehouseMap(el, layout, options = {}) {
  const b = layout.bounds;
  const dx = b.max_x - b.min_x;
  const dy = b.max_y - b.min_y;
  const fiducials = layout.fiducials ?? [];
  let state = {
    heat: options.heat ?? null, skips: options.skips ?? [], robots: options.robots ?? [],
    congestion: options.congestion ?? [],
  };

  // Equal scale: the plot area keeps the map's aspect ratio. If the container
  // has no height of its own, the height follows from the width.
  function fit() {
    const w = el.clientWidth || 800;
    const availW = w - MARGIN.left - MARGIN.right;
    if (options.autoHeight !== false) {
      const hgt = Math.round(Math.min(availW * (dy / dx), options.maxPlotHeight ?? 640));
      el.style.height = `${hgt + MARGIN.top + MARGIN.bottom}px`;
    }
    const availH = (el.clientHeight || 600) - MARGIN.top - MARGIN.bottom;
    const s = Math.min(availW / dx, availH / dy);
    return {
      left: MARGIN.left,
      top: MARGIN.top + (availH - s * dy) / 2,
      width: s * dx,
      height: s * dy,
      metresPerPx: 1 / s,
    };
  }

  const spacing = typicalSpacing(fiducials);
  let box = fit();
  // Dot diameter in px: at most ~90 % of the fiducial spacing, 3..11 px.
  const dotSize = () => Math.max(3, Math.min(11, (0.9 * spacing) / box.metresPerPx));
  const chart = echarts.init(el, null, { renderer: 'canvas' });

  function heatLookup() {
    const values = new Map();
    if (state.heat) for (const v of state.heat.values ?? []) values.set(v.fiducial, v);
    return values;
  }

  function overlaySeries() {
    const values = heatLookup();
    const heatData = [];
    const plainData = [];
    for (const f of fiducials) {
      const v = values.get(f.id);
      if (v && v.value !== null && v.value !== undefined) heatData.push([f.x, f.y, v.value, f.id, v.visits ?? null]);
      else plainData.push([f.x, f.y, null, f.id]);
    }
    const maxCount = Math.max(1, ...state.skips.map((s) => s.count ?? 1));
    return {
      heatData,
      series: [
        {
          id: 'fiducials-plain', name: state.heat ? 'Fiducial, no visits' : 'Fiducial', type: 'scatter',
          data: plainData, symbolSize: Math.max(2.5, dotSize() * 0.5), z: 4,
          itemStyle: { color: COLORS.fiducial, borderColor: '#6e7781', borderWidth: 0.8 },
        },
        {
          id: 'fiducials-heat', name: state.heat?.label ?? 'Heat', type: 'scatter', data: heatData,
          symbolSize: dotSize(), z: 5, itemStyle: { borderColor: '#ffffff', borderWidth: 0.6 },
        },
        {
          id: 'skips', name: 'Skip location', type: 'scatter', symbol: 'triangle', z: 6,
          data: state.skips.map((s) => [s.x, s.y, s.count ?? 1, s.fiducial]),
          symbolSize: (v) => dotSize() * (1.3 + 0.9 * Math.sqrt(v[2] / maxCount)),
          itemStyle: { color: 'rgba(0,0,0,0)', borderColor: COLORS.skip, borderWidth: 2 },
        },
        {
          id: 'robots', name: 'Robot', type: 'scatter', symbol: 'circle', z: 7,
          data: state.robots.map((r) => [r.x, r.y, r.id, r.state ?? '']),
          symbolSize: 10, itemStyle: { color: COLORS.robot, borderColor: '#fff', borderWidth: 1.5 },
        },
      ],
    };
  }

  function aislePx() {
    const a = layout.aisles ?? [];
    if (a.length < 2) return Infinity;
    const centres = a.map((x) => (x.corridor[0] + x.corridor[2]) / 2).sort((p, q) => p - q);
    let min = Infinity;
    for (let i = 1; i < centres.length; i++) min = Math.min(min, centres[i] - centres[i - 1]);
    return min / box.metresPerPx;
  }

  // Aisles tinted by blocked time (a share of the worst aisle's), over the
  // aisle floor and under the shelves; only aisles with some blocked time.
  function congestionSeries() {
    const items = state.congestion.filter((a) => (a.blocked_s ?? 0) > 0);
    if (!items.length) return [];
    const worst = Math.max(...items.map((a) => a.blocked_s));
    const [r, g, bl] = COLORS.congestion;
    return [{
      id: 'congestion', name: 'Aisle congestion (blocked time)', type: 'custom', z: 1.5,
      renderItem: (params, api) => {
        const alpha = 0.15 + 0.75 * (api.value(4) / worst);
        return renderRect(`rgba(${r},${g},${bl},${alpha.toFixed(3)})`, null, 0)(params, api);
      },
      data: items.map((a) => [...rectItem(a.corridor), a.blocked_s, a.number, a.blocks ?? 0]),
      itemStyle: { color: `rgb(${r},${g},${bl})` },
      encode: { x: [0, 2], y: [1, 3] }, clip: true,
    }];
  }

  function baseSeries() {
    const series = [];
    const rects = (id, name, items, fill, stroke, lw, z) => items.length && series.push({
      id, name, type: 'custom', renderItem: renderRect(fill, stroke, lw), data: items.map(rectItem),
      itemStyle: { color: fill, borderColor: stroke ?? fill },
      encode: { x: [0, 2], y: [1, 3] }, z, silent: true, clip: true,
    });
    rects('aisles', 'Aisle', (layout.aisles ?? []).map((a) => a.corridor), COLORS.aisle, null, 0, 1);
    series.push(...congestionSeries());
    // The routing grid's blocked cells: occupied and unknown space alike.
    rects('grid', 'Blocked (occupied or unknown)', gridRects(layout.grid), COLORS.grid, null, 0, 2);
    rects('shelves', 'Shelf', layout.shelves ?? [], COLORS.shelf, COLORS.shelfEdge, 0.8, 2);
    rects('walls', 'Wall', layout.walls ?? [], COLORS.wall, null, 0, 3);
    rects('obstacles', 'Obstacle', layout.obstacles ?? [], COLORS.obstacle, null, 0, 3);
    // Aisle numbers just below each aisle.
    if ((layout.aisles ?? []).length) {
      series.push({
        id: 'aisle-labels', name: 'Aisle label', type: 'scatter', symbolSize: 0, silent: true, z: 3,
        data: layout.aisles.map((a) => [(a.corridor[0] + a.corridor[2]) / 2, a.corridor[1], a.number]),
        labelLayout: { hideOverlap: true },
        label: {
          show: true, position: 'bottom', distance: 4,
          // Just the number where "Aisle n" would not fit under the aisle.
          formatter: (p) => (aislePx() < 44 ? `${p.value[2]}` : `Aisle ${p.value[2]}`),
          color: MUTED, fontSize: 10, fontFamily: FONT,
        },
      });
    }
    const kinds = [...new Set((layout.stations ?? []).map((s) => s.kind))];
    for (const kind of kinds) {
      series.push({
        id: `stations-${kind}`, name: `Station: ${kind}`, type: 'scatter', z: 8,
        symbol: STATION_SYMBOL[kind] ?? 'rect', symbolSize: kind === 'charging' ? 18 : 13,
        // Labels point inwards so they stay on the map.
        data: layout.stations.filter((s) => s.kind === kind).map((s) => ({
          value: [s.x, s.y, s.name],
          label: { position: s.x > (b.min_x + b.max_x) / 2 ? 'left' : 'right' },
        })),
        itemStyle: { color: COLORS.station[kind] ?? '#000', borderColor: '#fff', borderWidth: 1 },
        labelLayout: { hideOverlap: true },
        label: {
          show: true, formatter: (p) => p.value[2], color: TEXT, fontSize: 10,
          fontFamily: FONT, backgroundColor: 'rgba(255,255,255,0.8)', padding: [1, 3],
        },
      });
    }
    return series;
  }

  function scaleBar() {
    const len = niceLength(dx / 5);
    const px = len / box.metresPerPx;
    const x = box.left + 12;
    const y = box.top + box.height - 14;
    return {
      id: 'scale-bar',
      type: 'group',
      z: 100,
      children: [
        { type: 'rect', shape: { x: x - 6, y: y - 20, width: px + 12, height: 28 }, style: { fill: 'rgba(255,255,255,0.85)' } },
        { type: 'line', shape: { x1: x, y1: y, x2: x + px, y2: y }, style: { stroke: '#000', lineWidth: 2 } },
        { type: 'line', shape: { x1: x, y1: y - 5, x2: x, y2: y + 3 }, style: { stroke: '#000', lineWidth: 2 } },
        { type: 'line', shape: { x1: x + px, y1: y - 5, x2: x + px, y2: y + 3 }, style: { stroke: '#000', lineWidth: 2 } },
        {
          type: 'text', x: x + px / 2, y: y - 7,
          style: { text: `${len} m`, fill: '#000', font: `12px ${FONT}`, align: 'center', verticalAlign: 'bottom' },
        },
      ],
    };
  }

  function render() {
    const { series: overlay, heatData } = overlaySeries();
    const heatValues = heatData.map((d) => d[2]);
    const hi = heatValues.length ? Math.max(...heatValues) : 1;
    const lo = heatValues.length ? Math.min(...heatValues) : 0;
    const base = baseSeries();
    const legendNames = [...base.filter((s) => !['aisle-labels', 'aisles'].includes(s.id)).map((s) => s.name)];
    legendNames.push(overlay[0].name);
    if (state.skips.length) legendNames.push('Skip location');
    if (state.robots.length) legendNames.push('Robot');
    const legendHeight = legendNames.length * 18 + 8;
    chart.setOption({
      animation: false,
      textStyle: { fontFamily: FONT, color: TEXT },
      grid: { left: box.left, top: box.top, width: box.width, height: box.height },
      // Bounds to the millimetre: an imported map's 9.840000000000003 is no label.
      xAxis: axisDefaults('x (m)', { type: 'value', min: +b.min_x.toFixed(3), max: +b.max_x.toFixed(3), nameGap: 28, splitLine: { show: false } }),
      yAxis: axisDefaults('y (m)', { type: 'value', min: +b.min_y.toFixed(3), max: +b.max_y.toFixed(3), nameGap: 36, splitLine: { show: false } }),
      legend: {
        data: legendNames, orient: 'vertical', top: box.top, left: box.left + box.width + SIDE_GAP,
        itemWidth: 14, itemHeight: 10, itemGap: 8, textStyle: { fontSize: 11, color: TEXT }, selectedMode: false,
      },
      visualMap: state.heat && heatData.length ? [{
        type: 'continuous', seriesIndex: base.length + 1, dimension: 2, min: lo, max: hi > lo ? hi : lo + 1,
        inRange: { color: VIRIDIS }, calculable: false, left: box.left + box.width + SIDE_GAP + 4, top: box.top + legendHeight + 44, itemHeight: 160,
        text: [`${fmtHeat(hi)}`, `${fmtHeat(lo)}`], textGap: 6, precision: 1,
        textStyle: { color: TEXT, fontSize: 11 },
      }] : [],
      graphic: [scaleBar(), ...(state.heat ? [{
        id: 'heat-title', type: 'text', left: box.left + box.width + SIDE_GAP, top: box.top + legendHeight + 8,
        style: { text: `${state.heat.label}\n(${state.heat.unit})`, fill: TEXT, font: `bold 12px ${FONT}`, align: 'left' },
      }] : [])],
      tooltip: {
        trigger: 'item',
        formatter: (p) => {
          if (p.seriesId === 'fiducials-heat') {
            return `Fiducial ${p.value[3]}<br>${state.heat.label}: ${fmtHeat(p.value[2])} ${state.heat.unit}` +
              (p.value[4] !== null ? `<br>Visits: ${p.value[4]}` : '');
          }
          if (p.seriesId === 'fiducials-plain') return `Fiducial ${p.value[3]}`;
          if (p.seriesId === 'skips') return `Skips at fiducial ${p.value[3]}: ${p.value[2]}`;
          if (p.seriesId === 'congestion') {
            return `Aisle ${p.value[5]}<br>Blocked at its mouth: ${fmtHeat(p.value[4])} s in ${p.value[6]} waits`;
          }
          if (p.seriesId === 'robots') return `Robot ${p.value[2]} ${p.value[3]}`;
          if (String(p.seriesId).startsWith('stations-')) return p.value[2];
          return '';
        },
      },
      series: [...base, ...overlay],
    }, { replaceMerge: ['series', 'visualMap', 'graphic'] });
    const counts = {};
    chart.getModel().eachSeries((s) => { counts[s.id] = s.getData().count(); });
    el.dataset.fiducials = String((counts['fiducials-plain'] ?? 0) + (counts['fiducials-heat'] ?? 0));
    el.dataset.heatFiducials = String(counts['fiducials-heat'] ?? 0);
    el.dataset.skips = String(counts.skips ?? 0);
    el.dataset.congestedAisles = String(counts.congestion ?? 0);
    el.dataset.shelves = String(counts.shelves ?? 0);
    el.dataset.points = String(Object.values(counts).reduce((a, c) => a + c, 0));
  }

  function fmtHeat(v) {
    return Math.abs(v) >= 100 ? v.toFixed(0) : v.toFixed(1);
  }

  render();
  return {
    chart,
    update(next) {
      state = { ...state, ...next };
      render();
    },
    resize() {
      box = fit();
      chart.resize();
      render();
    },
    dispose() {
      chart.dispose();
    },
  };
}
