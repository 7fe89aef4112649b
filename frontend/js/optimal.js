// Optimal control panel: the torque history that minimises an objective under the limits
// (SLSQP over the analytical model, run as a job of kind 'optimize' with its iterations as
// progress), overlaid on the droop law it is compared with, and its table sent to the FE form.
import { ApiError, get, post } from './api.js';
import { ROWS } from './analytical.js';
import { Form, PI10, matchPreset, systemFields } from './form.js';
import { button, buttons, dataTable, kvTable, scaffold, setEnabled, statusLine, warningsList } from './layout.js';
import { axis, baseLayout, react, stacked } from './plots.js';
import { download, el, fmt, recordsCSV, setChildren } from './util.js';

const OPT_COLOR = '#2ca02c';
const REF_COLOR = '#d62728';
const ACTIVE = new Set(['queued', 'running']);

// the stacked rows of the overlay: the paper's five, and the hub power
export const OPT_ROWS = ROWS.filter((r) => ['arm_length', 'alpha', 'omega_hub', 'omega_corner', 'torque', 'power_hub'].includes(r.key));

const OBJECTIVES = [
  ['energy_hub', 'hub energy E_h'],
  ['energy_motor', 'motor energy (flywheel)'],
  ['power_peak', 'peak hub power'],
  ['time', 'deployment time'],
];
const UNITS = { energy_hub: 'J', energy_motor: 'J', power_peak: 'W', time: 's' };
const OBJECTIVE_TEXT = Object.fromEntries(OBJECTIVES);

// the paper's figures use its printed arm equations; the default is lagrange
export const PRESETS = {
  paper: { name: 'The paper\'s cell, its arm model (least droop 60.9 N m)', values: { 'system.arm_model': 'paper' } },
  bang: {
    name: 'Least time, |M| ≤ 60 N m (bang-bang)',
    values: { objective: 'time', 'limits.from': 'false', 'limits.torque_max': '60', 'limits.omega_margin': 'none', 'limits.hold_deployed': 'false', 'table.spacing': 'uniform', horizon: '1' },
  },
};

const fromLeast = (r) => r['limits.from'] === 'true';
const placeholder = (what) => (r) => (fromLeast(r) ? 'least droop' : what);

/** A knot value for a form list: 6 significant digits, round-off (|v| < 1e-9 peak) as 0. */
export function listText(values) {
  const peak = Math.max(0, ...values.map((v) => Math.abs(v)));
  return values.map((v) => (Math.abs(v) <= 1e-9 * peak ? '0' : String(Number(v.toPrecision(6))))).join(', ');
}

export function create(section, { saveURL, params, sendTo }) {
  const { inputs, results } = scaffold(section, {
    title: 'Optimal deployment control',
    intro: 'The hub torque history that deploys the arms with the least energy, the lowest peak power or in the least time under the motor\'s limits (SLSQP over the analytical model), against the droop law of the same limits.',
  });
  const form = new Form({
    prefix: 'o',
    onInput: () => saveURL(),
    groups: [
      { title: 'System', fields: systemFields() },
      {
        title: 'Problem',
        fields: [
          { key: 'omega_0', label: 'Initial hub rate', sym: 'ω<sub>0</sub>', unit: 'rad/s', def: PI10 },
          { key: 'objective', label: 'Minimise', unit: '–', def: 'energy_hub', type: 'select', options: OBJECTIVES },
          {
            key: 'table.variable', label: 'Table of', unit: '–', def: 'time', type: 'select',
            options: [['time', 'time t (open loop)'], ['arm_length', 'arm length L (feedback)']],
          },
          { key: 'table.knots', label: 'Knots', sym: 'K', unit: '–', def: '20', type: 'int', help: 'more knots: closer to the true optimum, one model run more per gradient; above 40 it runs as a longer job' },
          { key: 'table.spacing', label: 'Time knots', unit: '–', def: 'graded', type: 'select', options: [['graded', 'graded (fine early)'], ['uniform', 'uniform']], when: (r) => r['table.variable'] === 'time' },
          { key: 'horizon', label: 'Horizon', sym: '/ t<sub>d</sub>', unit: '–', def: '2', help: 'judged over [0, horizon × deadline], as the sizing search' },
          { key: 'flywheel.inertia', label: 'Flywheel inertia', sym: 'J<sub>f</sub>', unit: 'kg m²', def: '6.26', when: (r) => r.objective === 'energy_motor' },
        ],
      },
      {
        title: 'Limits',
        fields: [
          { key: 'limits.from', label: 'Limits of the least droop law', unit: '–', def: 'true', type: 'checkbox', send: false, help: 'the sizing search\'s least M_max for this cell: its peak torque and power, its t₁ as the deadline; a value given below overrides' },
          { key: 'limits.torque_max', label: 'Torque limit', sym: 'M<sub>max</sub>', unit: 'N m', def: '', optional: true, omitEmpty: true, placeholder: 'least droop', help: 'empty: the least droop law\'s limits, whether ticked or not' },
          { key: 'limits.power_max', label: 'Power limit', sym: 'P<sub>max</sub>', unit: 'W', def: '', optional: true, omitEmpty: true, placeholderFn: placeholder('none') },
          { key: 'limits.t_deployed_max', label: 'Deployed by', sym: 't<sub>d</sub>', unit: 's', def: '', optional: true, omitEmpty: true, placeholderFn: (r) => (fromLeast(r) ? 'least droop t₁' : (r.objective === 'time' ? 'none' : 'required')) },
          { key: 'limits.omega_margin', label: 'Hub rate above', sym: 'ω<sub>h,min</sub>', unit: 'rad/s', def: '', optional: true, omitEmpty: true, placeholder: 'ω₀/20', help: '"none": no margin' },
          { key: 'limits.hold_deployed', label: 'No coil-back after t_d', unit: '–', def: 'true', type: 'checkbox' },
          { key: 'limits.settling_time', label: 'Settling window', sym: 't<sub>s</sub>', unit: 's', def: '', optional: true, omitEmpty: true, placeholder: 'none', help: 'the last t_s of the horizon' },
          { key: 'limits.alpha_max', label: '|α| at most', sym: 'α<sub>max</sub>', unit: 'rad', def: '', optional: true, omitEmpty: true, placeholder: 'none', when: (r) => r['limits.settling_time'].trim() !== '' },
          { key: 'limits.omega_deviation_max', label: '|ω_h − ω_h(end)| at most', unit: 'rad/s', def: '', optional: true, omitEmpty: true, placeholder: 'none', when: (r) => r['limits.settling_time'].trim() !== '' },
          { key: 'limits.omega_final_min', label: 'Final hub rate from', unit: 'rad/s', def: '', optional: true, omitEmpty: true, placeholder: 'none' },
          { key: 'limits.omega_final_max', label: 'Final hub rate to', unit: 'rad/s', def: '', optional: true, omitEmpty: true, placeholder: 'none' },
        ],
      },
    ],
  });
  const preset = el('select', { id: 'o-preset' },
    el('option', { value: '', text: 'Custom inputs' }),
    ...Object.entries(PRESETS).map(([k, p]) => el('option', { value: k, text: p.name })));
  preset.addEventListener('change', () => {
    const p = PRESETS[preset.value];
    if (p) { form.reset(p.values); saveURL(); }
  });
  const syncPreset = () => { preset.value = matchPreset(form, PRESETS); };
  form.element.addEventListener('input', syncPreset);
  form.element.addEventListener('change', syncPreset);
  const runBtn = button('Optimise', null, { primary: true, type: 'submit', id: 'o-run' });
  const cancelBtn = button('Cancel', () => cancel(), { id: 'o-cancel', cls: 'danger', disabled: true });
  form.element.append(buttons(runBtn, cancelBtn));
  form.element.addEventListener('submit', (e) => { e.preventDefault(); run(); });
  inputs.append(el('div', { class: 'preset' }, el('label', { for: 'o-preset', text: 'Case' }), preset), form.element);

  // results side
  const status = statusLine();
  const bar = el('div', { class: 'bar' });
  const progress = el('div', { class: 'progress', id: 'o-progress', role: 'progressbar', 'aria-valuemin': '0', 'aria-valuemax': '100', 'aria-valuenow': '0', 'aria-label': 'Optimisation progress' }, bar);
  const progressText = el('div', { class: 'progress-text', id: 'o-progress-text', 'aria-live': 'polite' });
  const jobBox = el('div', { class: 'job-box', hidden: true }, progress, progressText);
  const verdict = el('div', { id: 'o-verdict' });
  const plot = el('div', { id: 'o-plot', class: 'plot plot-stacked', role: 'img', 'aria-label': 'The optimal and the droop runs: L_a, alpha, omega_h, omega_c, M_h and P_h' });
  const history = el('div', { id: 'o-history', class: 'plot', role: 'img', 'aria-label': 'The objective after each iteration' });
  const compare = el('div', { id: 'o-compare' });
  const constraints = el('div', { id: 'o-constraints' });
  const tableBox = el('div', { id: 'o-table' });
  const warnings = el('div', { id: 'o-warnings' });
  const exportBtns = [
    button('Send the table to the FE form', () => toFE(), { id: 'o-to-fe', title: 'Fill the FE model\'s form with this system, ω_0 and the optimal law' }),
    button('Export table (JSON control)', () => exportControl(), { id: 'o-export-control', title: 'The optimal law as a request\'s "control", ready for an analytical or FE request' }),
    button('Export result JSON', () => exportResult(), { id: 'o-export-json', title: 'The request and the whole result' }),
    button('Export table CSV', () => exportCSV(), { id: 'o-export-csv', title: 'The knots and their torques' }),
  ];
  setEnabled(exportBtns, false, 'Nothing to export yet: run the optimisation first.');
  const resultBox = el('div', { class: 'opt-result', hidden: true },
    verdict,
    el('h3', { text: 'The optimum (green) against the droop law (red, dashed)' }), plot,
    el('h3', { text: 'Beside the droop law' }), compare,
    el('h3', { text: 'The optimal table' }), tableBox,
    el('h3', { text: 'Constraints on the replay' }), constraints,
    el('h3', { text: 'Objective after each iteration' }), history,
    el('h3', { text: 'Warnings of the replayed run' }), warnings);
  results.append(status.node, jobBox, resultBox, buttons(...exportBtns));
  status.node.textContent = 'Press "Optimise": the least hub energy under the least droop law\'s limits takes a few seconds.';

  let jobId = null;
  let last = null; // {request, result, droop}
  let pollTimer = null;

  function requestBody() {
    const raw = form.raw();
    const body = form.body();
    if (fromLeast(raw)) body.limits_from = 'least_droop';
    body.limits = body.limits || {};
    if (raw['limits.omega_margin'].trim().toLowerCase() === 'none') body.limits.omega_margin = null;
    if (body.objective !== 'energy_motor') delete body.flywheel;
    return body;
  }

  function setProgress(p, text) {
    const pct = Math.max(0, Math.min(100, 100 * (p || 0)));
    bar.style.width = `${pct}%`;
    progress.setAttribute('aria-valuenow', pct.toFixed(1));
    progressText.textContent = text;
  }

  async function run() {
    const body = requestBody();
    form.clearErrors();
    clearTimeout(pollTimer);
    runBtn.disabled = true;
    status.busy('Submitting the optimisation…');
    try {
      const job = await post('/jobs', { kind: 'optimize', params: body });
      jobId = job.id;
      progress.dataset.job = job.id;
      jobBox.hidden = false;
      progress.dataset.status = 'queued';
      setProgress(0, 'queued, waiting for a worker…');
      cancelBtn.disabled = false;
      status.busy(`Optimising (job ${job.id})…`);
      poll(job.id, body);
    } catch (err) {
      runBtn.disabled = false;
      if (err.status === 422) {
        form.showServerErrors(err.fieldErrors);
        status.error('The server rejected some inputs: see the messages at the fields.');
      } else status.error(err.message);
    }
  }

  async function poll(id, body) {
    if (id !== jobId) return;
    let job;
    try {
      job = await get(`/jobs/${encodeURIComponent(id)}`);
    } catch (err) {
      status.error(err.message);
      runBtn.disabled = false;
      cancelBtn.disabled = true;
      return;
    }
    progress.dataset.status = job.status;
    if (ACTIVE.has(job.status)) {
      const msg = job.status === 'queued' ? 'queued, waiting for a worker…' : (job.message && !/^running$/i.test(job.message) ? job.message : 'starting (the start law, the least droop law)…');
      setProgress(job.progress, msg);
      pollTimer = setTimeout(() => poll(id, body), 300);
      return;
    }
    cancelBtn.disabled = true;
    runBtn.disabled = false;
    if (!job.result_available) {
      setProgress(job.progress, `${job.status}${job.error ? `: ${job.error}` : ''}`);
      status.error(`The optimisation job ${id} ${job.status}${job.error ? `: ${job.error}` : ''}.`);
      return;
    }
    setProgress(job.status === 'succeeded' ? 1 : job.progress, `${job.status}: ${job.message}`);
    try {
      const result = await get(`/jobs/${encodeURIComponent(id)}/result`);
      const droop = await droopRun(body, result);
      last = { request: body, result, droop };
      setEnabled(exportBtns, true);
      render();
      if (result.success) status.ok(`Optimal: ${OBJECTIVE_TEXT[result.objective]} ${fmt(result.fun)} ${UNITS[result.objective]} after ${result.iterations} iterations, ${result.model_runs} model runs (${fmt(result.wall_time, 3)} s).`);
      else if (result.status === 'cancelled') status.ok(`Cancelled: ${result.message}`);
      else status.error(result.message);
    } catch (err) {
      status.error(err instanceof ApiError ? err.message : String(err));
    }
  }

  async function cancel() {
    if (!jobId) return;
    try {
      await post(`/jobs/${encodeURIComponent(jobId)}/cancel`);
      status.busy('Cancelling: the optimisation stops before its next model run…');
    } catch (err) {
      status.error(err.message);
    }
  }

  /** The droop law it is compared with: the least droop law of the limits, or the one
   * stalling at the torque limit (the optimiser's start) when the limits were given. */
  async function droopRun(body, result) {
    const ref = result.reference?.control;
    const control = ref || { law: 'droop', torque_max: result.limits.torque_max, omega_max: result.problem.omega_0 };
    const req = {
      system: body.system,
      control,
      simulation: { t_end: result.problem.t_end, omega_0: result.problem.omega_0, samples: body.output_samples || 1001 },
    };
    const run = await post('/analytical/simulate', req);
    return { request: req, result: run, name: ref ? `least droop, M_max ${fmt(ref.torque_max)} N m (sizing)` : `droop stalling at the torque limit, ${fmt(control.torque_max)} N m` };
  }

  function render() {
    const { result: r, droop } = last;
    resultBox.hidden = false;
    const ok = r.success;
    const unit = UNITS[r.objective];
    setChildren(verdict, el('div', { class: `verdict ${ok ? 'feasible' : 'infeasible'}`, id: 'o-verdict-card' },
      el('strong', { text: ok ? `Optimal: ${OBJECTIVE_TEXT[r.objective]} = ${fmt(r.fun)} ${unit}` : `${r.status}${r.failure ? ` (${r.failure})` : ''}` }),
      el('div', { text: r.message }),
      el('div', { class: 'note', text: `${r.method}, ${r.iterations} iterations, ${r.model_runs} model runs, largest constraint excess ${fmt(r.constraint_violation)}, arm model ${r.arm_model}, ${fmt(r.wall_time, 3)} s.` }),
      r.binding_constraint ? el('div', { text: `Binding constraint: ${r.binding_constraint}` }) : null));
    const runs = [
      { name: `optimal (${r.table ? `${r.table.variable === 'time' ? 'M(t)' : 'M(L)'}, ${r.table.knots.length} knots` : 'droop parameters'})`, color: OPT_COLOR, data: r.run },
      { name: droop.name, color: REF_COLOR, dash: 'dash', data: droop.result },
    ];
    const td = r.limits?.t_deployed_max;
    stacked(plot, OPT_ROWS, runs, {
      height: 112,
      vlines: [...(td != null ? [{ x: td, color: '#555' }] : []), ...runs.filter((x) => x.data?.summary?.t_deployed != null).map((x) => ({ x: x.data.summary.t_deployed, color: x.color }))],
    });
    const rs = r.replay || {};
    const ds = droop.result.summary || {};
    const em = (run) => (Array.isArray(run.energy_motor) && run.energy_motor.length ? run.energy_motor[run.energy_motor.length - 1] : null);
    setChildren(compare, dataTable([
      { key: 'name', label: 'law' },
      { key: 't_deployed', label: 't<sub>1</sub>', unit: 's' },
      { key: 'torque_peak', label: 'M<sub>peak</sub>', unit: 'N m' },
      { key: 'power_hub_peak', label: 'P<sub>h,max</sub>', unit: 'W' },
      { key: 'energy_hub', label: 'E<sub>h</sub>', unit: 'J' },
      { key: 'omega_hub_min', label: 'ω<sub>h,min</sub>', unit: 'rad/s' },
      { key: 'omega_hub_final', label: 'ω<sub>h</sub>(end)', unit: 'rad/s' },
    ], [
      { name: runs[0].name, ...rs },
      { name: runs[1].name, ...ds, energy_motor: em(droop.result) },
    ], { cards: true }),
    el('p', { class: 'note', id: 'o-compare-note', text: compareNote(r, ds) }));
    if (r.table) {
      const unitK = r.table.variable === 'time' ? 's' : 'm';
      const peak = Math.max(0, ...r.table.torque.map(Math.abs));
      // the solver's round-off at a bound (1e-14 N m) shown as the bound, 0
      const rows = r.table.knots.map((k, i) => ({ k, m: Math.abs(r.table.torque[i]) <= 1e-9 * peak ? 0 : r.table.torque[i] }));
      setChildren(tableBox, el('details', { open: true }, el('summary', { text: `${rows.length} knots (${r.table.variable === 'time' ? 't' : 'L'}, torque); linear between knots, the end values held` }),
        dataTable([{ key: 'k', label: r.table.variable === 'time' ? 't' : 'L', unit: unitK }, { key: 'm', label: 'M', unit: 'N m' }], rows)));
    } else {
      setChildren(tableBox, kvTable(Object.entries(r.control).filter(([k]) => k !== 'law').map(([k, v]) => [k, v, { torque_max: 'N m', omega_max: 'rad/s', off_time: 's' }[k]])));
    }
    setChildren(constraints, dataTable([
      { key: 'constraint', label: 'constraint' },
      { key: 'side', label: 'side' },
      { key: 'value', label: 'value' },
      { key: 'bound', label: 'bound' },
      { key: 'excess', label: 'excess', fmt: (v) => fmt(v, 3) },
      { key: 'active', label: 'at its bound' },
    ], r.constraints || [], { rowClass: (c) => (c.excess > 1e-3 ? 'bad' : '') }));
    const hist = (r.history || []).map((v, i) => ({ i, v }));
    react(history, [{ type: 'scatter', mode: 'lines+markers', x: hist.map((h) => h.i), y: hist.map((h) => h.v), line: { color: OPT_COLOR }, name: r.objective, hovertemplate: `%{y:.5g} ${unit}<extra>iteration %{x}</extra>` }],
      baseLayout({ height: 220, showlegend: false, margin: { l: 70, r: 16, t: 12, b: 44 }, xaxis: axis({ title: { text: 'iteration' }, dtick: hist.length > 12 ? undefined : 1 }), yaxis: axis({ title: { text: `${r.objective} [${unit}]` } }) }));
    setChildren(warnings, warningsList(r.run?.warnings || r.replay?.warnings));
  }

  function compareNote(r, ds) {
    const rs = r.replay || {};
    if (r.objective === 'energy_hub' && rs.energy_hub != null && ds.energy_hub > 0) {
      return `Over the same horizon the optimum needs ${fmt(ds.energy_hub / rs.energy_hub, 3)} times less hub energy than the droop law (${fmt(rs.energy_hub)} J against ${fmt(ds.energy_hub)} J). Dotted lines: the deadline (grey) and each run's t₁.`;
    }
    if (r.objective === 'power_peak' && rs.power_hub_peak != null) {
      return `Peak hub power ${fmt(rs.power_hub_peak)} W against the droop law's ${fmt(ds.power_hub_peak)} W. Dotted lines: the deadline (grey) and each run's t₁.`;
    }
    if (r.objective === 'time' && rs.t_deployed != null) {
      return `Deployed at ${fmt(rs.t_deployed)} s against the droop law's ${ds.t_deployed != null ? `${fmt(ds.t_deployed)} s` : 'never'}.`;
    }
    return 'Dotted lines: the deadline (grey) and each run\'s t₁.';
  }

  function feValues() {
    const r = last.result;
    const raw = form.raw();
    const values = {};
    for (const [k, v] of Object.entries(raw)) if (k.startsWith('system.')) values[k] = v;
    values['simulation.omega_0'] = String(r.problem.omega_0);
    const c = r.control;
    values['control.law'] = c.law;
    if (c.law === 'table') {
      values['control.table_variable'] = c.table_variable;
      values['control.knots'] = listText(c.knots);
      values['control.knot_torques'] = listText(c.knot_torques);
    } else {
      for (const k of ['torque_max', 'omega_max', 'off_time']) values[`control.${k}`] = c[k] == null ? '' : String(Number(c[k].toPrecision(8)));
    }
    return values;
  }

  function toFE() {
    if (!last) return;
    sendTo('fe', feValues());
  }

  function exportControl() {
    if (last) download('spinweb-optimal-control.json', JSON.stringify(last.result.control, null, 1));
  }
  function exportResult() {
    if (last) download('spinweb-optimal.json', JSON.stringify({ request: last.request, result: last.result }, null, 1));
  }
  function exportCSV() {
    if (!last) return;
    const r = last.result;
    const rows = r.table ? r.table.knots.map((k, i) => ({ [r.table.variable === 'time' ? 't [s]' : 'arm_length [m]']: k, 'torque [N m]': r.table.torque[i] })) : [r.control];
    download('spinweb-optimal-table.csv', recordsCSV(rows), 'text/csv');
  }

  form.loadURL(params);
  syncPreset();
  return {
    form,
    urlEntries: () => form.urlEntries(),
    onShow() {
      for (const p of [plot, history]) if (p.data) window.Plotly.Plots.resize(p);
    },
  };
}
