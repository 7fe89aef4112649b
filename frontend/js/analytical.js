// Analytical panel: the 3-DOF arm model (Eqs. 10-29), paper presets, stacked graphs, overlays.
import { post } from './api.js';
import { Form, PI10, controlFields, matchPreset, simulationFields, systemFields } from './form.js';
import { button, buttons, dataTable, scaffold, setEnabled, staleMarker, statusLine, warningsList } from './layout.js';
import { COLORS, stacked } from './plots.js';
import { download, el, fmt, seriesCSV } from './util.js';

// the paper's figures use its printed arm equations (arm model "paper"); the default is lagrange
const PAPER = { 'system.arm_model': 'paper' };
export const PRESETS = {
  fig10: { name: 'Fig. 10 — droop, 126 N m, π/10 rad/s', values: { ...PAPER } },
  fig7: { name: 'Fig. 7 — no control, from π/10 rad/s', values: { ...PAPER, 'control.law': 'none', 'simulation.omega_0': PI10 } },
  fig9: { name: 'Fig. 9 — spin-up to π/10 in 75 s', values: { ...PAPER, 'control.law': 'spin_up', 'control.ramp_time': '75' } },
  fig13: { name: 'Fig. 13 — droop, torque off at 100 s', values: { ...PAPER, 'control.off_time': '100' } },
};

export const ROWS = [
  { key: 'arm_length', title: 'L<sub>a</sub> [m]', unit: 'm' },
  { key: 'alpha', title: 'α [rad]', unit: 'rad' },
  { key: 'omega_hub', title: 'ω<sub>h</sub> [rad/s]', unit: 'rad/s' },
  { key: 'omega_corner', title: 'ω<sub>c</sub> [rad/s]', unit: 'rad/s' },
  { key: 'torque', title: 'M<sub>h</sub> [N m]', unit: 'N m' },
  { key: 'tension', title: 'N [N]', unit: 'N' },
  { key: 'power_hub', title: 'P<sub>h</sub> [W]', unit: 'W' },
];
const FLYWHEEL_ROWS = [
  { key: 'omega_flywheel', title: 'ω<sub>f</sub> [rad/s]', unit: 'rad/s' },
  { key: 'power_flywheel', title: 'P<sub>f</sub> [W]', unit: 'W' },
];

export const SUMMARY_COLUMNS = [
  { key: 't_deployed', label: 't<sub>1</sub>', unit: 's' },
  { key: 'omega_hub_min', label: 'ω<sub>h,min</sub>', unit: 'rad/s' },
  { key: 'torque_peak', label: 'M<sub>peak</sub>', unit: 'N m' },
  { key: 'power_hub_peak', label: 'P<sub>h,max</sub>', unit: 'W' },
  { key: 'power_flywheel_peak', label: 'P<sub>f,max</sub>', unit: 'W' },
  { key: 'energy_hub', label: 'E<sub>h</sub>', unit: 'J' },
  {
    key: 'flags', label: 'flags', value: (r) => {
      const f = flags(r);
      return f.length ? f.join(', ') : 'none';
    },
  },
];

/** The failure flags of a summary, as short texts. */
export function flags(r) {
  const f = [];
  if (r.hub_reversed) f.push(`hub reversed${r.t_hub_reversal != null ? ` at ${fmt(r.t_hub_reversal)} s` : ''}`);
  if (r.coiled_back) f.push('coiled back');
  if (r.slack) f.push('slack arm');
  if (r.flywheel_rate_margin != null && r.flywheel_rate_margin < 1) f.push(`disc over its allowable rate (×${fmt(1 / r.flywheel_rate_margin, 3)})`);
  if (r.power_margin != null && r.power_margin < 1) f.push(`over the power limit (×${fmt(1 / r.power_margin, 3)})`);
  return f;
}

const MAX_RUNS = 8;

const fw = (r) => r['flywheel.enabled'] === 'true';
const fwCheck = (kind) => (r) => fw(r) && r['flywheel.check'] === kind;

export function create(section, { saveURL, params }) {
  const { inputs, results } = scaffold(section, {
    title: 'Analytical arm model',
    intro: 'Arms coiled on a hub driven by a control torque (the paper\'s Eqs. 10-29). Runs are overlaid to compare.',
  });
  const form = new Form({
    prefix: 'a',
    onInput: () => saveURL(),
    groups: [
      { title: 'System', fields: systemFields() },
      { title: 'Control', fields: controlFields() },
      { title: 'Simulation', fields: simulationFields() },
      {
        title: 'Flywheel (optional)',
        fields: [
          { key: 'flywheel.enabled', label: 'Counter-rotating flywheel', unit: '–', def: 'false', type: 'checkbox', send: false },
          { key: 'flywheel.inertia', label: 'Inertia', sym: 'J<sub>f</sub>', unit: 'kg m²', def: '6.26', when: fw },
          { key: 'flywheel.omega_0', label: 'Initial rate', sym: 'ω<sub>f0</sub>', unit: 'rad/s', def: '', optional: true, placeholder: 'zero total momentum', when: fw },
          {
            key: 'flywheel.check', label: 'Disc rate limit', unit: '–', def: 'material', type: 'select', send: false, when: fw,
            options: [['material', 'Eq. 9: material, r_f'], ['rate', 'a given ω_f,max'], ['none', 'not checked']],
            help: 'warn when |ω_f| exceeds the disc\'s allowable rate',
          },
          { key: 'flywheel.material.density', label: 'Density', sym: 'ρ', unit: 'kg/m³', def: '4450', when: fwCheck('material') },
          { key: 'flywheel.material.poisson_ratio', label: 'Poisson\'s ratio', sym: 'ν', unit: '–', def: '0.33', when: fwCheck('material') },
          { key: 'flywheel.material.ultimate_strength', label: 'Ultimate strength', sym: 'σ', unit: 'Pa', def: '900e6', when: fwCheck('material') },
          { key: 'flywheel.radius', label: 'Disc radius', sym: 'r<sub>f</sub>', unit: 'm', def: '0.4', when: fwCheck('material') },
          { key: 'flywheel.safety_factor', label: 'Safety factor', sym: 'SF', unit: '–', def: '1.3', when: fwCheck('material') },
          { key: 'flywheel.omega_allowable', label: 'Allowable disc rate', sym: 'ω<sub>f,max</sub>', unit: 'rad/s', def: '', when: fwCheck('rate'), help: 'Budgets & flywheel gives it (Eq. 9)' },
          { key: 'flywheel.power_limit', label: 'Motor power limit', sym: 'P<sub>lim</sub>', unit: 'W', def: '', optional: true, omitEmpty: true, placeholder: 'not checked', when: fw },
        ],
      },
    ],
  });

  const preset = el('select', { id: 'a-preset' },
    el('option', { value: '', text: 'Custom inputs' }),
    ...Object.entries(PRESETS).map(([k, p]) => el('option', { value: k, text: p.name })));
  preset.addEventListener('change', () => {
    const p = PRESETS[preset.value];
    if (!p) return;
    form.reset(p.values);
    saveURL();
  });
  const syncPreset = () => { preset.value = matchPreset(form, PRESETS); };
  form.element.addEventListener('input', syncPreset);
  form.element.addEventListener('change', syncPreset);

  const overlay = el('input', { type: 'checkbox', id: 'a-overlay', checked: true });
  const runBtn = button('Run', null, { primary: true, type: 'submit', id: 'a-run' });
  form.element.append(buttons(
    runBtn,
    el('label', { class: 'inline', for: 'a-overlay' }, overlay, ' overlay on earlier runs'),
    button('Clear runs', () => { runs.length = 0; stale.clear(); render(); }, { id: 'a-clear' }),
  ));
  inputs.append(el('div', { class: 'preset' }, el('label', { for: 'a-preset', text: 'Paper case' }), preset), form.element);

  const status = statusLine();
  const runList = el('ul', { class: 'runs', 'aria-label': 'Runs' });
  const plot = el('div', { id: 'a-plot', class: 'plot plot-stacked', role: 'img', 'aria-label': 'Stacked time histories of L_a, alpha, omega_h, omega_c, M_h, N and P_h' });
  const summary = el('div', { class: 'summary' });
  const exportBtns = [
    button('Export JSON', () => exportRun('json'), { id: 'a-export-json', title: 'The latest run, request and result' }),
    button('Export CSV', () => exportRun('csv'), { id: 'a-export-csv', title: 'The latest run\'s time series' }),
    button('Export all runs (JSON)', () => download('spinweb-analytical-runs.json', JSON.stringify(runs.map(({ request, result, name }) => ({ name, request, result })), null, 1)), { id: 'a-export-all', title: 'Every run shown, requests and results' }),
  ];
  const stale = staleMarker(results);
  results.append(status.node, runList, plot, el('h3', { text: 'Summary' }), summary, buttons(...exportBtns));

  const runs = [];
  let counter = 0;
  let controller = null;

  // what sets the run apart: the law and its parameters, then every other input that differs
  // from the form's defaults (arm model, flywheel, hub radius, ...); a preset by its name
  function label(body) {
    const p = PRESETS[preset.value];
    if (p) return p.name;
    const c = body.control || {};
    const parts = [c.law];
    if (c.law === 'droop') parts.push(`M_max ${fmt(c.torque_max)} N m, ω_max ${fmt(c.omega_max)} rad/s${c.off_time != null ? `, off ${fmt(c.off_time)} s` : ''}`);
    if (c.law === 'spin_up') parts.push(`ω_max ${fmt(c.omega_max)} rad/s, Δt ${fmt(c.ramp_time)} s`);
    if (c.law === 'scheduled') parts.push(`M ${fmt(c.torque)} N m to ${fmt(c.until_fraction)} H`);
    const rest = form.changes((k) => k.startsWith('control.') || k === 'flywheel.enabled' || k.startsWith('flywheel.'));
    if (body.flywheel) rest.push(`flywheel J_f ${fmt(body.flywheel.inertia)} kg m²`);
    return [...parts, ...rest].join(' · ');
  }

  const same = (a, b) => JSON.stringify(a) === JSON.stringify(b);

  async function run() {
    const body = form.body();
    const twin = runs.find((r) => same(r.request, body));
    if (twin && !form.hasErrors()) {
      // the same inputs as a run on screen: no second, identical run
      stale.clear();
      status.ok(`Run #${twin.id} has these inputs and is shown already; change an input to add a run.`);
      return;
    }
    form.clearErrors();
    if (controller) controller.abort();
    controller = new AbortController();
    status.busy('Simulating…');
    runBtn.disabled = true;
    const t0 = performance.now();
    try {
      const result = await post('/analytical/simulate', body, { signal: controller.signal });
      counter += 1;
      if (!overlay.checked) runs.length = 0;
      const used = new Set(runs.map((r) => r.color));
      const color = COLORS.find((c) => !used.has(c)) || COLORS[counter % COLORS.length];
      runs.push({ id: counter, name: `#${counter} ${label(body)}`, color, request: body, result });
      while (runs.length > MAX_RUNS) runs.shift();
      stale.clear();
      status.ok(`${result.message || 'Done.'} (${((performance.now() - t0) / 1000).toFixed(2)} s, ${result.t.length} samples)`);
      render();
    } catch (err) {
      if (err.name === 'AbortError') return;
      if (err.status === 422) {
        form.showServerErrors(err.fieldErrors);
        status.error('The server rejected some inputs: see the messages at the fields.');
      } else {
        status.error(err.message);
      }
      if (runs.length) stale.set(`Out of date: the runs below are of earlier inputs; the latest inputs were rejected${err.status === 422 ? ' (see the messages at the fields)' : ''}.`);
    } finally {
      runBtn.disabled = false;
    }
  }

  form.element.addEventListener('submit', (e) => { e.preventDefault(); run(); });
  // corrected back to the inputs of a run on screen: the runs are no longer out of date
  const recheck = () => {
    if (!stale.node.hidden && runs.some((r) => same(r.request, form.body()))) { stale.clear(); status.clear(); }
  };
  form.element.addEventListener('input', recheck);
  form.element.addEventListener('change', recheck);

  function exportRun(kind) {
    const r = runs[runs.length - 1];
    if (!r) { status.error('Nothing to export yet: run the model first.'); return; }
    if (kind === 'json') download(`spinweb-analytical-${r.id}.json`, JSON.stringify({ request: r.request, result: r.result }, null, 1));
    else download(`spinweb-analytical-${r.id}.csv`, seriesCSV(r.result), 'text/csv');
  }

  function render() {
    setEnabled(exportBtns, runs.length > 0, 'Nothing to export yet: run the model first.');
    runList.replaceChildren(...runs.map((r) => el('li', {},
      el('span', { class: 'swatch', style: `background:${r.color}` }),
      el('span', { class: 'run-name', text: r.name }),
      el('button', {
        type: 'button', class: 'icon', title: `Remove run ${r.id}`, 'aria-label': `Remove run ${r.id}`, text: '×',
        onclick: () => { runs.splice(runs.indexOf(r), 1); render(); },
      }))));
    const withFlywheel = runs.some((r) => Array.isArray(r.result.power_flywheel));
    const rows = withFlywheel ? [...ROWS, ...FLYWHEEL_ROWS] : ROWS;
    if (runs.length) {
      stacked(plot, rows, runs.map((r) => ({ name: r.name, color: r.color, data: r.result })), {
        vlines: runs.filter((r) => r.result.summary?.t_deployed != null).map((r) => ({ x: r.result.summary.t_deployed, color: r.color })),
        height: 118,
      });
    } else if (plot.data) {
      window.Plotly.purge(plot);
    }
    summary.replaceChildren();
    if (!runs.length) { summary.append(el('p', { text: 'No runs yet.' })); return; }
    summary.append(dataTable(
      [{ key: 'name', label: 'run', value: (r) => el('span', { class: 'run-cell' }, el('span', { class: 'swatch', style: `background:${r.color}` }), r.name) },
        ...SUMMARY_COLUMNS.map((c) => ({ ...c, value: c.value ? (r) => c.value(r.result.summary || {}) : (r) => r.result.summary?.[c.key] }))],
      runs,
      { rowClass: (r) => (flags(r.result.summary || {}).length ? 'bad' : ''), cards: true },
    ));
    summary.append(el('p', { class: 'note', text: 't₁ is the first time L ≥ 0.95 H (dotted lines in the graphs).' }));
    for (const r of runs) {
      summary.append(el('details', { class: 'run-warnings', open: r === runs[runs.length - 1] && r.result.warnings?.length ? true : undefined },
        el('summary', { text: `Warnings of ${r.name} (${r.result.warnings?.length || 0})` }),
        warningsList(r.result.warnings)));
    }
  }
  render();

  form.loadURL(params);
  syncPreset();
  let shown = false;
  return {
    form,
    urlEntries: () => form.urlEntries(),
    onShow() {
      if (!shown) { shown = true; run(); }
      if (plot.data) window.Plotly.Plots.resize(plot);
    },
  };
}
