// Budgets & flywheel panel: Eqs. 1-4 of a free deployment, flywheel disc sizing (Eqs. 8-9).
import { post } from './api.js';
import { Form, systemFields } from './form.js';
import { button, buttons, kvTable, scaffold, setEnabled, staleMarker, statusLine } from './layout.js';
import { CONFIG, axis, baseLayout, logTicks, react } from './plots.js';
import { download, el, figure, fmt, recordsCSV } from './util.js';

/* global Plotly */

const BUDGET_ROWS = [
  ['inertia_initial', 'Stowed inertia <span class="sym">J<sub>s0</sub></span> (Eq. 3)', 'kg m²'],
  ['inertia_final', 'Deployed inertia <span class="sym">J<sub>s1</sub></span> (Eq. 4)', 'kg m²'],
  ['omega_initial', 'Initial rate <span class="sym">ω<sub>s0</sub></span>', 'rad/s'],
  ['omega_final', 'Final rate, free <span class="sym">ω<sub>s1</sub></span>', 'rad/s'],
  ['omega_ratio', 'Rate ratio <span class="sym">ω<sub>s1</sub>/ω<sub>s0</sub></span>', '–'],
  ['angular_momentum', 'Angular momentum <span class="sym">L<sub>s</sub></span>', 'kg m²/s'],
  ['kinetic_energy_initial', 'Kinetic energy <span class="sym">K<sub>s0</sub></span> (Eq. 2)', 'J'],
  ['kinetic_energy_final', 'Kinetic energy <span class="sym">K<sub>s1</sub></span> (Eq. 2)', 'J'],
  ['energy_to_remove', 'Energy to remove <span class="sym">K<sub>s0</sub> − K<sub>s1</sub></span>', 'J'],
];
const FLYWHEEL_ROWS = [
  ['omega_allowable', 'Allowable disc rate <span class="sym">ω<sub>f,max</sub></span> (Eq. 9)', 'rad/s'],
  ['omega_required', 'Required disc rate <span class="sym">ω<sub>f1</sub></span> (Eq. 8)', 'rad/s'],
  ['margin', 'Margin <span class="sym">ω<sub>f,max</sub>/ω<sub>f1</sub></span>', '–'],
  ['thickness', 'Thickness evaluated <span class="sym">t</span>', 'm'],
  ['thickness_min', 'Least thickness <span class="sym">t<sub>min</sub></span>', 'm'],
  ['mass', 'Disc mass', 'kg'],
  ['inertia', 'Disc inertia <span class="sym">J<sub>f</sub></span>', 'kg m²'],
  ['inertia_web', 'Deployed system inertia <span class="sym">J<sub>s1</sub></span>', 'kg m²'],
  ['kinetic_energy_flywheel', 'Disc kinetic energy', 'J'],
  ['kinetic_energy_web', 'Web kinetic energy', 'J'],
];

export function create(section, { saveURL, params }) {
  const { inputs, results } = scaffold(section, {
    title: 'Budgets & flywheel',
    intro: 'Angular momentum and energy of a free deployment (Eqs. 1-4), and the counter-rotating disc that holds the deployed web\'s momentum (Eqs. 8-9).',
  });
  const form = new Form({
    prefix: 'b',
    onInput: () => saveURL(),
    groups: [
      { title: 'System', fields: systemFields({ hub_radius: '1.0' }) },
      {
        title: 'Free deployment',
        fields: [{ key: 'omega_0', label: 'Stowed spin rate', sym: 'ω<sub>s0</sub>', unit: 'rad/s', def: '12.6' }],
      },
      {
        title: 'Flywheel disc',
        fields: [
          { key: 'material.density', label: 'Density', sym: 'ρ', unit: 'kg/m³', def: '4450' },
          { key: 'material.poisson_ratio', label: 'Poisson\'s ratio', sym: 'ν', unit: '–', def: '0.33' },
          { key: 'material.ultimate_strength', label: 'Ultimate strength', sym: 'σ', unit: 'Pa', def: '900e6' },
          { key: 'safety_factor', label: 'Safety factor', sym: 'SF', unit: '–', def: '1.3' },
          { key: 'radius', label: 'Disc radius', sym: 'r<sub>f</sub>', unit: 'm', def: '0.4' },
          { key: 'thickness', label: 'Thickness', sym: 't', unit: 'm', def: '0.035', optional: true, placeholder: 't_min' },
          { key: 'omega_web_final', label: 'Final web rate', sym: 'ω<sub>s1</sub>', unit: 'rad/s', def: '0.25*2*pi/60', help: '0.25 rpm = 0.25*2*pi/60 rad/s' },
        ],
      },
    ],
  });
  const runBtn = button('Compute', null, { primary: true, type: 'submit', id: 'b-run' });
  form.element.append(buttons(runBtn));
  inputs.append(form.element);

  const status = statusLine();
  const verdict = el('div', { class: 'verdict', id: 'b-verdict' });
  const tables = el('div', { class: 'two-col' });
  const plotBudget = el('div', { id: 'b-plot-budget', class: 'plot', role: 'img', 'aria-label': 'Inertia and energy before and after deployment' });
  const plotFlywheel = el('div', { id: 'b-plot-flywheel', class: 'plot', role: 'img', 'aria-label': 'Required disc rate against thickness, with the allowable rate' });
  let last = null;
  const exportBtns = [
    button('Export JSON', () => last && download('spinweb-budgets-flywheel.json', JSON.stringify(last, null, 1)), { id: 'b-export-json', title: 'Requests and results' }),
    button('Export CSV', () => last && download('spinweb-budgets-flywheel.csv', recordsCSV(flat(last)), 'text/csv'), { id: 'b-export-csv', title: 'Every quantity with its unit' }),
  ];
  setEnabled(exportBtns, false, 'Nothing to export yet: press Compute first.');
  const stale = staleMarker(results);
  results.append(status.node, verdict, tables, el('div', { class: 'plot-grid' },
    figure('Free deployment: stowed (s0) and deployed (s1)', plotBudget),
    figure('Flywheel: required disc rate against thickness', plotFlywheel)), buttons(...exportBtns));

  function flat(d) {
    const rows = [];
    for (const [k, , unit] of BUDGET_ROWS) rows.push({ part: 'budgets', quantity: k, value: d.budgets[k], unit });
    for (const [k, , unit] of FLYWHEEL_ROWS) rows.push({ part: 'flywheel', quantity: k, value: d.flywheel[k], unit });
    rows.push({ part: 'flywheel', quantity: 'feasible', value: d.flywheel.feasible, unit: '-' });
    return rows;
  }

  async function run() {
    const body = form.body();
    if (last && JSON.stringify(last.body) === JSON.stringify(body) && !form.hasErrors()) {
      stale.clear();
      status.ok('These inputs are the ones shown: the results are up to date.');
      return;
    }
    form.clearErrors();
    status.busy('Computing…');
    runBtn.disabled = true;
    const bBody = { system: body.system, omega_0: body.omega_0 };
    const fBody = { ...body };
    delete fBody.omega_0;
    const [b, f] = await Promise.allSettled([post('/budgets', bBody), post('/flywheel', fBody)]);
    runBtn.disabled = false;
    const errs = [b, f].filter((x) => x.status === 'rejected').map((x) => x.reason);
    if (errs.length) {
      const detail = errs.flatMap((e) => e.fieldErrors);
      if (detail.length) {
        const seen = new Set();
        form.showServerErrors(detail.filter((d) => { const k = JSON.stringify(d.loc) + d.msg; if (seen.has(k)) return false; seen.add(k); return true; }));
        status.error('The server rejected some inputs: see the messages at the fields.');
      } else status.error(errs[0].message);
      if (last) stale.set('Out of date: the results below are of earlier inputs; the latest inputs were rejected.');
      return;
    }
    last = { request: { budgets: bBody, flywheel: fBody }, budgets: b.value, flywheel: f.value };
    Object.defineProperty(last, 'body', { value: body, enumerable: false }); // not exported
    stale.clear();
    setEnabled(exportBtns, true);
    status.ok('Done.');
    render(body);
  }
  form.element.addEventListener('submit', (e) => { e.preventDefault(); run(); });
  const recheck = () => {
    if (last && !stale.node.hidden && JSON.stringify(last.body) === JSON.stringify(form.body())) { stale.clear(); status.clear(); }
  };
  form.element.addEventListener('input', recheck);
  form.element.addEventListener('change', recheck);

  function render(body) {
    const { budgets, flywheel } = last;
    const ok = flywheel.feasible;
    verdict.className = `verdict ${ok ? 'feasible' : 'infeasible'}`;
    verdict.replaceChildren(
      el('strong', { text: ok ? 'Flywheel feasible' : 'Flywheel NOT feasible' }),
      el('span', { text: ok
        ? ` — the disc needs ${fmt(flywheel.omega_required)} rad/s of ${fmt(flywheel.omega_allowable)} rad/s allowable (margin ${fmt(flywheel.margin, 3)}).`
        : ` — the disc would need ${fmt(flywheel.omega_required)} rad/s, more than the ${fmt(flywheel.omega_allowable)} rad/s allowable: make it at least ${fmt(flywheel.thickness_min * 1000)} mm thick.` }),
    );
    const fwRows = FLYWHEEL_ROWS.map(([k, lab, unit]) => [lab, flywheel[k], unit,
      { cls: k === 'omega_required' || k === 'margin' ? (ok ? 'good' : 'bad') : '' }]);
    fwRows.push(['Feasible <span class="sym">ω<sub>f1</sub> ≤ ω<sub>f,max</sub></span>', ok ? 'yes' : 'no', '–', { cls: ok ? 'good' : 'bad' }]);
    tables.replaceChildren(
      kvTable(BUDGET_ROWS.map(([k, lab, unit]) => [lab, budgets[k], unit]), 'Free deployment budget'),
      kvTable(fwRows, 'Flywheel disc'),
    );
    const groups = [
      ['inertia J', 'kg m²', budgets.inertia_initial, budgets.inertia_final],
      ['kinetic energy K', 'J', budgets.kinetic_energy_initial, budgets.kinetic_energy_final],
      ['spin rate ω', 'rad/s', budgets.omega_initial, budgets.omega_final],
    ];
    const layout = baseLayout({
      height: 350, hovermode: 'closest', showlegend: false, bargap: 0.25,
      margin: { l: 86, r: 16, t: 8, b: 40 },
    });
    const rowH = 1 / 3;
    const traces = groups.map(([name, unit, a, b], i) => {
      const n = i === 0 ? '' : String(i + 1);
      const top = 1 - i * rowH;
      layout[`yaxis${n}`] = { domain: [top - rowH + 0.16, top - 0.01], showline: true, mirror: true, linecolor: '#444', anchor: `x${n}`, automargin: true };
      layout[`xaxis${n}`] = {
        type: 'log', dtick: 1, exponentformat: 'power', gridcolor: '#e8e8e8', showline: true, mirror: true, linecolor: '#444', anchor: `y${n}`,
        title: { text: `${name} [${unit}]`, font: { size: 11 }, standoff: 0 }, ticklen: 3,
      };
      return {
        type: 'bar', orientation: 'h', y: ['deployed s1', 'stowed s0'], x: [b, a], xaxis: `x${n}`, yaxis: `y${n}`,
        marker: { color: ['#ff7f0e', '#1f77b4'] }, text: [fmt(b), fmt(a)], textposition: 'auto',
        hovertemplate: `%{y}: %{x:.4g} ${unit}<extra>${name}</extra>`,
      };
    });
    react(plotBudget, traces, layout, CONFIG);
    // omega_required scales as 1/t (J_f = rho pi r^4 t / 2)
    const t0 = flywheel.thickness;
    const tmin = flywheel.thickness_min;
    const lo = Math.min(t0, tmin) / 3;
    const hi = Math.max(t0, tmin) * 3;
    const ts = Array.from({ length: 60 }, (_, i) => lo * (hi / lo) ** (i / 59));
    const req = ts.map((t) => (flywheel.omega_required * t0) / t);
    const wmax = flywheel.omega_allowable;
    const yLo = Math.min(...req, wmax);
    const yHi = Math.max(...req, wmax);
    const tminMM = tmin * 1000;
    react(plotFlywheel, [
      { type: 'scatter', mode: 'lines', name: 'required ω<sub>f1</sub>(t)', x: ts.map((t) => t * 1000), y: req, line: { color: '#1f77b4' }, hovertemplate: '%{y:.4g} rad/s' },
      { type: 'scatter', mode: 'lines', name: 'allowable ω<sub>f,max</sub>', x: [lo * 1000, hi * 1000], y: [wmax, wmax], line: { color: '#d62728', dash: 'dash' }, hovertemplate: '%{y:.4g} rad/s' },
      { type: 'scatter', mode: 'markers', name: `this disc, t = ${fmt(t0 * 1000)} mm`, x: [t0 * 1000], y: [flywheel.omega_required], marker: { size: 10, color: ok ? '#2ca02c' : '#d62728', symbol: ok ? 'circle' : 'x' }, hovertemplate: 't = %{x:.4g} mm: %{y:.4g} rad/s' },
      { type: 'scatter', mode: 'markers', name: `t<sub>min</sub> = ${fmt(tminMM)} mm`, x: [tminMM], y: [wmax], marker: { size: 9, color: '#444', symbol: 'diamond-open' }, hovertemplate: 't_min = %{x:.4g} mm' },
    ], baseLayout({
      height: 330, hovermode: 'closest',
      margin: { l: 64, r: 12, t: 10, b: 96 },
      legend: { orientation: 'h', x: 0, y: -0.3, yanchor: 'top', font: { size: 11 } },
      xaxis: axis({ type: 'log', title: { text: 'disc thickness t [mm]', standoff: 4 }, ...logTicks(lo * 1000, hi * 1000) }),
      yaxis: axis({ type: 'log', title: { text: 'disc rate [rad/s]' }, ...logTicks(yLo, yHi) }),
      // t_min: a dotted line down to the axis and its value written out
      shapes: [{ type: 'line', xref: 'x', yref: 'paper', x0: tminMM, x1: tminMM, y0: 0, y1: 1, line: { color: '#444', width: 1, dash: 'dot' } }],
      annotations: [{
        xref: 'x', yref: 'paper', x: Math.log10(tminMM), y: 0.98, yanchor: 'top', xanchor: 'left', xshift: 4, showarrow: false,
        text: `t<sub>min</sub> = ${fmt(tminMM)} mm`, font: { size: 11, color: '#333' }, bgcolor: 'rgba(255,255,255,0.85)',
      }],
    }), CONFIG);
  }

  form.loadURL(params);
  let shown = false;
  return {
    form,
    urlEntries: () => form.urlEntries(),
    onShow() {
      if (!shown) { shown = true; run(); }
      for (const p of [plotBudget, plotFlywheel]) if (p.data) Plotly.Plots.resize(p);
    },
  };
}
