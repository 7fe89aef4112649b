// Plotly helpers: the paper's stacked time histories, log-log charts, common styling.
/* global Plotly */

export const COLORS = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2', '#7f7f7f', '#bcbd22'];

export const CONFIG = {
  responsive: true,
  displaylogo: false,
  modeBarButtonsToRemove: ['lasso2d', 'select2d'],
  toImageButtonOptions: { format: 'png', scale: 2 },
};

const FONT = { family: 'system-ui, -apple-system, "Segoe UI", Roboto, sans-serif', size: 12, color: '#222' };

/** Plotly.react with the div's CSS height set to the layout's: responsive resizes keep it. */
export function react(div, data, layout, config = CONFIG) {
  if (layout.height) div.style.height = `${layout.height}px`;
  return Plotly.react(div, data, layout, config);
}

export function baseLayout(extra = {}) {
  return {
    font: FONT,
    paper_bgcolor: '#fff',
    plot_bgcolor: '#fff',
    margin: { l: 70, r: 16, t: 28, b: 44 },
    hovermode: 'x unified',
    legend: { orientation: 'h', x: 0, y: 1.02, yanchor: 'bottom', font: { size: 11 } },
    ...extra,
  };
}

export function axis(extra = {}) {
  return {
    showline: true, linecolor: '#444', mirror: true, ticks: 'outside', zeroline: false,
    gridcolor: '#e8e8e8', automargin: true, ...extra,
  };
}

/** Paper-style rows: the quantities of `rows` ({key, title}) against t, one x axis for all. */
export function stacked(div, rows, runs, { height = 140, xTitle = 't [s]', vlines = [] } = {}) {
  const n = rows.length;
  const gap = 0.018;
  const h = (1 - gap * (n - 1)) / n;
  const layout = baseLayout({
    height: Math.max(360, n * height + 80),
    margin: { l: 78, r: 16, t: 30, b: 44 },
    showlegend: true,
  });
  layout.xaxis = axis({ title: { text: xTitle }, anchor: `y${n}` });
  const traces = [];
  rows.forEach((row, i) => {
    const yname = i === 0 ? 'yaxis' : `yaxis${i + 1}`;
    const top = 1 - i * (h + gap);
    layout[yname] = axis({ domain: [top - h, top], title: { text: row.title, font: { size: 12 } }, type: row.log ? 'log' : 'linear' });
    if (i < n - 1) layout[yname].anchor = 'x';
    runs.forEach((run) => {
      const y = run.data[row.key];
      if (!Array.isArray(y)) return;
      traces.push({
        type: 'scatter', mode: 'lines', x: run.data.t, y,
        name: run.name, legendgroup: run.name, showlegend: traces.every((t) => t.name !== run.name),
        line: { color: run.color, width: run.width || 1.6, dash: run.dash || 'solid' },
        xaxis: 'x', yaxis: i === 0 ? 'y' : `y${i + 1}`,
        hovertemplate: `%{y:.4g} ${row.unit || ''}`,
      });
    });
  });
  layout.shapes = vlines.map((v) => ({
    type: 'line', xref: 'x', yref: 'paper', x0: v.x, x1: v.x, y0: 0, y1: 1,
    line: { color: v.color, width: 1, dash: 'dot' },
  }));
  // the x axis belongs to the bottom row; move it there
  layout.xaxis.anchor = `y${n === 1 ? '' : n}`;
  return react(div, traces, layout);
}

const SUP = { '-': '⁻', 0: '⁰', 1: '¹', 2: '²', 3: '³', 4: '⁴', 5: '⁵', 6: '⁶', 7: '⁷', 8: '⁸', 9: '⁹' };
const pow10 = (k) => (k === 0 ? '1' : k === 1 ? '10' : `10${String(k).replace(/./g, (c) => SUP[c])}`);
const nice = (v) => Number(v.toPrecision(12));
function full(v) {
  const s = String(nice(v));
  return /e/.test(s) ? v.toExponential(0).replace('e+', 'e') : s;
}

/**
 * Ticks of a log axis over the data range [lo, hi], every labelled value written in full
 * (no abbreviated "2 5" minor labels): over more than three decades the decades (as 10ⁿ when
 * one lies outside 1e-3..1e4), over one to three decades 1, 2 and 5 of each decade, within a
 * decade every 1..9; the other integer multiples are minor ticks without labels. Returns the
 * axis attributes ({} leaves Plotly's own ticks, e.g. for a range too narrow).
 */
export function logTicks(lo, hi) {
  if (!(lo > 0) || !(hi >= lo) || !Number.isFinite(hi)) return {};
  const a = lo / 1.6;
  const b = hi * 1.6; // Plotly's autorange pads the data range; ticks outside are not drawn
  const span = Math.log10(hi / lo);
  const keep = span > 3 ? [1] : span > 0.8 ? [1, 2, 5] : [1, 2, 3, 4, 5, 6, 7, 8, 9];
  const k0 = Math.floor(Math.log10(a));
  const k1 = Math.ceil(Math.log10(b));
  const major = [];
  const minor = [];
  for (let k = k0; k <= k1; k += 1) {
    for (let m = 1; m <= 9; m += 1) {
      const v = nice(m * 10 ** k);
      if (v < a || v > b) continue;
      (keep.includes(m) ? major : minor).push(v);
    }
  }
  if (major.filter((v) => v >= lo / 1.05 && v <= hi * 1.05).length < 2 && span < 0.8) return {};
  const powers = span > 3 && major.some((v) => v < 1e-3 || v > 1e4);
  return {
    tickmode: 'array',
    tickvals: major,
    ticktext: major.map((v) => (powers ? pow10(Math.round(Math.log10(v))) : full(v))),
    minor: span > 6 ? undefined : { tickmode: 'array', tickvals: minor, ticks: 'outside', ticklen: 3, showgrid: false },
  };
}

/** [least, largest] positive finite value of some arrays. */
export function positiveRange(...arrays) {
  let lo = Infinity;
  let hi = -Infinity;
  for (const arr of arrays) for (const v of arr || []) if (v > 0 && Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  return [lo, hi];
}

/** One chart: traces [{name, x, y, color}], log axes, no legend (the panel draws one). */
export function loglog(div, traces, { xTitle, yTitle, height = 280, title, showlegend = false } = {}) {
  const [x0, x1] = positiveRange(...traces.map((t) => t.x));
  const [y0, y1] = positiveRange(...traces.map((t) => t.y));
  const layout = baseLayout({
    height,
    hovermode: 'closest',
    showlegend,
    title: title ? { text: title, font: { size: 13 }, x: 0.01, xanchor: 'left', y: 0.98 } : undefined,
    margin: { l: 70, r: 12, t: title ? 40 : 12, b: 44 },
    xaxis: axis({ type: 'log', title: { text: xTitle }, ...logTicks(x0, x1) }),
    yaxis: axis({ type: 'log', title: { text: yTitle }, ...logTicks(y0, y1) }),
  });
  const data = traces.map((t) => ({
    type: 'scatter', mode: 'lines+markers', marker: { size: 6 }, line: { width: 1.5, color: t.color },
    ...t,
  }));
  return react(div, data, layout);
}

export function purge(div) {
  if (div && div.data) Plotly.purge(div);
}
