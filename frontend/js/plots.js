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

function axis(extra = {}) {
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

/** One chart: traces [{name, x, y, color}], log axes. */
export function loglog(div, traces, { xTitle, yTitle, height = 280, title } = {}) {
  const layout = baseLayout({
    height,
    hovermode: 'closest',
    title: title ? { text: title, font: { size: 13 }, x: 0.01, xanchor: 'left', y: 0.98 } : undefined,
    margin: { l: 70, r: 12, t: title ? 56 : 30, b: 44 },
    legend: { orientation: 'h', x: 0, y: 1.0, yanchor: 'bottom', font: { size: 11 } },
    xaxis: axis({ type: 'log', title: { text: xTitle } }),
    yaxis: axis({ type: 'log', title: { text: yTitle }, exponentformat: 'power', dtick: 1 }),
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
