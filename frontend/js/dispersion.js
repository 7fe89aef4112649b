// Dispersion panel: a study of the analytical or FE model under tolerances, run as a
// `dispersion` job (its members fanned out over the workers): the success probability with
// its interval, histograms of the figures with the limits drawn, a tornado chart of the
// rank correlations, and the members as CSV (docs/dispersion.md).
import { get, getText, post } from './api.js';
import { Form, controlFields, simulationFields, systemFields } from './form.js';
import { button, buttons, dataTable, scaffold, setEnabled, staleMarker, statusLine, warningsList } from './layout.js';
import { CONFIG, axis, baseLayout, react } from './plots.js';
import { download, el, figure, fmt, parseNumber, setChildren } from './util.js';

const ACTIVE = new Set(['queued', 'running']);

/** The fields a member may disperse (docs/dispersion.md, "Dispersed inputs"): path, label. */
export const FIELDS = [
  ['system.hub_mass', 'hub mass m_h [kg]'],
  ['system.hub_radius', 'hub radius r_h [m]'],
  ['system.hub_inertia', 'hub inertia J_h [kg m²]'],
  ['system.web_side', 'web side S [m]'],
  ['system.web_mass', 'web mass m_w [kg]'],
  ['system.corner_mass', 'corner mass m_c [kg]'],
  ['control.torque_max', 'stall torque M_max [N m]'],
  ['control.omega_max', 'max hub rate ω_max [rad/s]'],
  ['simulation.omega_0', 'initial rate ω_0 [rad/s]'],
  ['simulation.t_end', 'simulated time t_end [s]'],
  ['damping', 'FE damping ζ [–]', 'fe'],
  ['mass_damping', 'FE mass damping c [1/s]', 'fe'],
  ['contact_friction', 'FE hub friction μ [–]', 'fe'],
  ['cable.youngs_modulus', 'FE cable modulus E [Pa]', 'fe'],
];

/** Distributions and which of the four parameter columns each takes. */
export const DISTRIBUTIONS = {
  truncated_normal: { text: 'truncated normal', cols: ['mean', 'std', 'lower', 'upper'] },
  normal: { text: 'normal', cols: ['mean', 'std'] },
  uniform: { text: 'uniform', cols: ['lower', 'upper'] },
  lognormal: { text: 'log-normal', cols: ['median', 'sigma'] },
};
const COLS = [
  { key: 'a', label: 'mean / median', names: ['mean', 'median'], placeholder: 'base value' },
  { key: 'b', label: 'std / σ(ln x)', names: ['std', 'sigma'] },
  { key: 'c', label: 'lower', names: ['lower'], placeholder: 'none' },
  { key: 'd', label: 'upper', names: ['upper'], placeholder: 'none' },
];
const REQUIRED = new Set(['std', 'sigma']);
const PARAM_LABELS = { mean: 'Mean', median: 'Median', std: 'Std deviation', sigma: 'σ of ln x', lower: 'Lower end', upper: 'Upper end' };
const UNIFORM_REQUIRED = new Set(['lower', 'upper']);

/** The paper's droop study (docs/dispersion.md): [path, distribution, a, b, c, d]. */
export const DEFAULT_ROWS = [
  ['system.hub_mass', 'truncated_normal', '', '3', '50', ''],
  ['system.hub_inertia', 'truncated_normal', '', '99.225', '992.25', ''],
  ['control.torque_max', 'truncated_normal', '', '3.3', '0', ''],
  ['simulation.omega_0', 'uniform', '', '', '0.98*pi/10', '1.02*pi/10'],
];

export const FIGURES = [
  { key: 't_deployed', title: 'Deployment time t<sub>1</sub>', unit: 's' },
  { key: 'omega_hub_min', title: 'Least hub rate ω<sub>h,min</sub>', unit: 'rad/s' },
  { key: 'torque_peak', title: 'Peak torque |M|', unit: 'N m' },
  { key: 'power_hub_peak', title: 'Peak hub power', unit: 'W' },
  { key: 'energy_hub', title: 'Hub energy E<sub>h</sub>', unit: 'J' },
  { key: 'taut_fraction_final', title: 'Taut cables at t<sub>end</sub> (FE)', unit: '–' },
  { key: 'corner_radius_final', title: 'Corner radius at t<sub>end</sub> (FE)', unit: 'm' },
];

const STYLE = `
.disp-row .field { grid-template-columns: minmax(0, 1fr) 10.5rem 4.6rem; }
.disp-row select { max-width: 100%; }
.disp-row.invalid { border-color: var(--bad, #c0564f); background: var(--bad-bg, #fdf0ef); }
.disp-row .buttons { margin: 2px 0 0; }
.disp-prob { font-size: 1.15rem; margin: 6px 0; }
.disp-prob strong { font-size: 1.5rem; }
`;

/** One dispersed item of the request from a row [path, dist, a, b, c, d]. */
export function rowItem(row) {
  const [path, dist, ...vals] = row;
  const item = { path, distribution: dist };
  const spec = DISTRIBUTIONS[dist] || DISTRIBUTIONS.normal;
  COLS.forEach((c, i) => {
    const name = c.names.find((n) => spec.cols.includes(n));
    if (!name) return;
    const text = String(vals[i] ?? '').trim();
    if (text === '') {
      if (REQUIRED.has(name) || (dist === 'uniform' && UNIFORM_REQUIRED.has(name))) item[name] = null;
      return; // left out: the base's value (mean, median) or no cut (lower, upper)
    }
    const v = parseNumber(text);
    item[name] = Number.isNaN(v) ? text : v;
  });
  return item;
}

/** A parsed CSV (the members): header names and rows of strings. */
export function parseCSV(text) {
  const lines = text.replace(/\r/g, '').split('\n').filter((l) => l !== '');
  const split = (line) => {
    const out = [];
    let cur = '';
    let q = false;
    for (let i = 0; i < line.length; i += 1) {
      const ch = line[i];
      if (q) {
        if (ch === '"' && line[i + 1] === '"') { cur += '"'; i += 1; } else if (ch === '"') q = false; else cur += ch;
      } else if (ch === '"') q = true;
      else if (ch === ',') { out.push(cur); cur = ''; } else cur += ch;
    }
    out.push(cur);
    return out;
  };
  const header = lines.length ? split(lines[0]) : [];
  return { header, rows: lines.slice(1).map(split) };
}

export function create(section, { saveURL, params }) {
  document.head.append(el('style', { text: STYLE }));
  const { inputs, results } = scaffold(section, {
    title: 'Dispersion study',
    intro: 'How likely is the deployment to succeed with these tolerances? Every member runs the base case with its own draw of the dispersed inputs, as tasks on the job queue\'s workers, and is judged by the sizing search\'s criteria.',
  });
  const isFE = (r) => r.model === 'fe';
  const base = (f) => ({ ...f, transmitAs: `base.${f.key}` });
  const system = systemFields().map((f) => {
    if (f.key === 'system.hub_inertia') return { ...f, def: '1984.5' };
    if (f.key === 'system.arm_model') return { ...f, def: 'paper', when: (r) => !isFE(r) };
    if (f.key === 'system.coiled_mass_on_hub') return { ...f, when: (r) => !isFE(r) && r['system.arm_model'] === 'paper' };
    return f;
  });
  const simulation = simulationFields().map((f) => (f.key === 'simulation.initial_length' ? { ...f, when: (r) => !isFE(r) } : f));
  const form = new Form({
    prefix: 'd',
    onInput: () => saveURL(),
    groups: [
      {
        title: 'Study',
        fields: [
          { key: 'model', label: 'Model of the members', unit: '–', def: 'analytical', type: 'select', options: [['analytical', 'analytical'], ['fe', 'FE (one task per member)']] },
          { key: 'members', label: 'Members', sym: 'N', unit: '–', def: '1000', type: 'int', help: 'FE: a few; each member is one FE run' },
          { key: 'seed', label: 'Seed', unit: '–', def: '1', type: 'int', help: 'the same seed gives the same members' },
          {
            key: 'sampling', label: 'Sampling', unit: '–', def: 'mc', type: 'select',
            options: [['mc', 'Monte Carlo'], ['lhs', 'Latin hypercube'], ['sobol', 'Sobol\''], ['saltelli', 'Saltelli (Sobol\' indices)']],
          },
          { key: 'confidence', label: 'Interval level', unit: '–', def: '0.95' },
        ],
      },
      { title: 'Base case: system', fields: system.map(base) },
      { title: 'Base case: control', fields: controlFields({ torque_max: '66' }).map(base) },
      {
        title: 'Base case: simulation',
        fields: [
          ...simulation.map(base),
          base({ key: 'mesh_width', label: 'FE mesh width', sym: 'w', unit: 'm', def: '', omitEmpty: true, placeholder: 'default', when: isFE }),
        ],
      },
      {
        title: 'Success criteria',
        fields: [
          { key: 'criteria.deployed_fraction', label: 'Deployed at', sym: 'L/H', unit: '–', def: '0.95' },
          { key: 'criteria.omega_fraction', label: 'Hub rate above', sym: '|ω<sub>h</sub>|/ω<sub>max</sub>', unit: '–', def: '0.05', optional: true, placeholder: 'not judged' },
          { key: 'criteria.horizon', label: 'Judged until', sym: '/ t<sub>1</sub>', unit: '–', def: '2' },
          { key: 'criteria.deployed_by', label: 'Deployed by', sym: 't<sub>1,max</sub>', unit: 's', def: '', optional: true, placeholder: 't_end' },
          { key: 'criteria.coil_back', label: 'No coil-back after t₁', unit: '–', def: 'true', type: 'checkbox' },
          { key: 'criteria.torque_limit', label: 'Torque limit', sym: 'M<sub>lim</sub>', unit: 'N m', def: '', optional: true, placeholder: 'none' },
          { key: 'criteria.power_limit', label: 'Hub power limit', sym: 'P<sub>lim</sub>', unit: 'W', def: '', optional: true, placeholder: 'none' },
          { key: 'criteria.taut_fraction', label: 'Taut cables at t_end', unit: '–', def: '', omitEmpty: true, placeholder: 'default', when: isFE },
        ],
      },
    ],
  });
  form.keyMap = Object.fromEntries(form.fields.filter((f) => f.transmitAs).map((f) => [f.transmitAs, f.key]));

  // the dispersed inputs: one row each
  let rows = DEFAULT_ROWS.map((r) => [...r]);
  if (params.get('d.rows')) {
    try {
      const parsed = JSON.parse(params.get('d.rows'));
      if (Array.isArray(parsed) && parsed.every((r) => Array.isArray(r) && r.length === 6)) rows = parsed.map((r) => r.map(String));
    } catch { /* a broken link: the defaults */ }
  }
  const rowsBox = el('div', { id: 'd-rows', class: 'disp-rows' });
  const rowsError = el('div', { class: 'form-error', role: 'alert', id: 'd-rows-error', hidden: true });
  const addBtn = button('Add an input', () => { rows.push(['control.omega_max', 'truncated_normal', '', '', '', '']); renderRows(); saveURL(); }, { id: 'd-add-row' });
  const unitOf = (path) => (FIELDS.find((f) => f[0] === path)?.[1].match(/\[(.*)\]$/) || [])[1] || '–';

  function renderRows() {
    const model = form.raw().model;
    setChildren(rowsBox, rows.map((row, i) => {
      const id = (what) => `d-row-${i}-${what}`;
      const path = el('select', { id: id('path'), name: id('path') },
        ...FIELDS.filter((f) => model === 'fe' || f[2] !== 'fe').map(([p, t]) => el('option', { value: p, text: t.replace(/ \[.*\]$/, '') })));
      path.value = row[0];
      const dist = el('select', { id: id('dist'), name: id('dist') },
        ...Object.entries(DISTRIBUTIONS).map(([k, d]) => el('option', { value: k, text: d.text })));
      dist.value = row[1];
      const spec = DISTRIBUTIONS[row[1]] || DISTRIBUTIONS.normal;
      const field = (label, input, unit) => el('div', { class: 'field' }, el('label', { for: input.id, text: label }), input, el('span', { class: 'unit', text: `[${unit}]` }));
      const params = COLS.map((c, j) => {
        const used = c.names.find((n) => spec.cols.includes(n));
        if (!used) return null;
        const required = REQUIRED.has(used) || (row[1] === 'uniform' && UNIFORM_REQUIRED.has(used));
        const input = el('input', {
          type: 'text', inputmode: 'decimal', spellcheck: 'false', id: id(c.key), name: id(c.key),
          placeholder: required ? 'required' : c.placeholder || '',
        });
        input.value = row[j + 2];
        input.addEventListener('input', () => { row[j + 2] = input.value; saveURL(); rowsError.hidden = true; });
        return field(PARAM_LABELS[used], input, used === 'sigma' ? '–' : unitOf(row[0]));
      });
      path.addEventListener('change', () => { row[0] = path.value; renderRows(); saveURL(); });
      dist.addEventListener('change', () => { row[1] = dist.value; renderRows(); saveURL(); });
      const remove = el('button', { type: 'button', class: 'small', text: 'Remove', 'aria-label': `Remove dispersed input ${i + 1}`, disabled: rows.length === 1 });
      remove.addEventListener('click', () => { rows.splice(i, 1); renderRows(); saveURL(); });
      return el('fieldset', { class: 'group disp-row', dataset: { row: String(i) } },
        el('legend', { text: `Dispersed input ${i + 1}` }),
        field('Field', path, unitOf(row[0])), field('Distribution', dist, '–'), ...params,
        el('div', { class: 'buttons' }, remove));
    }));
  }
  form.element.addEventListener('change', (e) => { if (e.target?.name === 'model') renderRows(); });

  const submitBtn = button('Run the study', null, { primary: true, type: 'submit', id: 'd-submit' });
  form.element.prepend(el('p', { class: 'note', text: 'The dispersed inputs, SI units (an empty mean or median is the base case\'s value); the base case and the criteria follow.' }), rowsBox, buttons(addBtn), rowsError);
  form.element.append(buttons(submitBtn));
  inputs.append(form.element);
  renderRows();

  // results side
  const status = statusLine();
  const bar = el('div', { class: 'bar' });
  const progress = el('div', { class: 'progress', id: 'd-progress', role: 'progressbar', 'aria-valuemin': '0', 'aria-valuemax': '100', 'aria-valuenow': '0', 'aria-label': 'Members done' }, bar);
  const progressText = el('div', { class: 'progress-text', id: 'd-progress-text', 'aria-live': 'polite' });
  const cancelBtn = button('Cancel study', () => cancel(), { id: 'd-cancel', cls: 'danger', disabled: true });
  const jobTitle = el('span', { id: 'd-job-title', text: 'No study yet.' });
  const jobBox = el('div', { class: 'job-box' }, el('div', { class: 'job-head' }, jobTitle, cancelBtn), progress, progressText);
  const resultTitle = el('h3', { id: 'd-result-title' });
  const prob = el('div', { class: 'disp-prob', id: 'd-probability' });
  const probPlot = el('div', { id: 'd-plot-probability', class: 'plot', role: 'img', 'aria-label': 'Success probability and its interval' });
  const failuresBox = el('div', { id: 'd-failures' });
  const histGrid = el('div', { class: 'plot-grid', id: 'd-histograms' });
  const tornadoOutput = el('select', { id: 'd-tornado-output', 'aria-label': 'Output of the tornado chart' });
  const tornado = el('div', { id: 'd-plot-tornado', class: 'plot', role: 'img', 'aria-label': 'Rank correlation of the output with each dispersed input' });
  const sensNote = el('p', { class: 'note', id: 'd-sensitivity-note' });
  const warnBox = el('div', { id: 'd-warnings' });
  const exportBtns = [
    button('Export members CSV', () => exportCSV(), { id: 'd-export-csv', title: 'One row per member: drawn inputs, outcome, figures, worker' }),
    button('Export JSON', () => exportJSON(), { id: 'd-export-json', title: 'The study and its aggregate' }),
  ];
  setEnabled(exportBtns, false, 'Nothing to export yet: run a study first.');
  const resultBox = el('div', { class: 'disp-result', id: 'd-result', hidden: true },
    resultTitle, prob, probPlot, failuresBox,
    el('h3', { text: 'Figures of the members (successes and failures; dotted: 5th, 50th, 95th percentile; red: the limits)' }), histGrid,
    el('h3', { text: 'Sensitivity: rank correlation with each dispersed input' }),
    el('div', { class: 'preset' }, el('label', { for: 'd-tornado-output', text: 'Output' }), tornadoOutput),
    tornado, sensNote,
    el('h3', { text: 'Warnings' }), warnBox);
  const stale = staleMarker(results);
  results.append(status.node, jobBox, resultBox, buttons(...exportBtns));
  status.node.textContent = 'Set the base case and the tolerances, then "Run the study" (1000 analytical members take a few seconds).';

  let currentId = params.get('d.job') || null;
  let pollTimer = null;
  let last = null; // {id, request, result, csv}

  function request() {
    const body = form.body();
    return {
      model: body.model,
      base: body.base,
      dispersed: rows.map(rowItem),
      members: body.members,
      seed: body.seed,
      sampling: body.sampling,
      criteria: body.criteria,
      confidence: body.confidence,
    };
  }

  function rowErrors(detail) {
    const mine = [];
    const rest = [];
    for (const d of detail || []) {
      const loc = (d.loc || []).map(String);
      const i = loc.indexOf('dispersed');
      if (i >= 0) mine.push({ d, row: /^\d+$/.test(loc[i + 1] || '') ? Number(loc[i + 1]) : null, at: loc.slice(i + 2).filter((p) => !DISTRIBUTIONS[p]).join('.') });
      else rest.push(d);
    }
    for (const fs of rowsBox.querySelectorAll('.disp-row')) fs.classList.remove('invalid');
    setChildren(rowsError, mine.map(({ d, row, at }) => el('div', { text: `${row === null ? 'dispersed inputs' : `input ${row + 1}`}${at ? ` (${at})` : ''}: ${d.msg}` })));
    rowsError.hidden = !mine.length;
    for (const { row } of mine) rowsBox.querySelector(`[data-row="${row}"]`)?.classList.add('invalid');
    return rest;
  }

  async function submit() {
    const req = request();
    form.clearErrors();
    rowErrors([]);
    submitBtn.disabled = true;
    status.busy('Submitting…');
    try {
      const job = await post('/jobs', { kind: 'dispersion', params: req });
      status.ok(`Study ${job.id} submitted.`);
      follow(job.id);
    } catch (err) {
      if (err.status === 422) {
        form.showServerErrors(rowErrors(err.fieldErrors));
        status.error('The server rejected some inputs: see the messages at the fields.');
        if (last) stale.set('Out of date: the result below is of earlier inputs; the latest inputs were rejected.');
      } else status.error(err.message);
    } finally {
      submitBtn.disabled = false;
    }
  }
  form.element.addEventListener('submit', (e) => { e.preventDefault(); submit(); });

  function setProgress(p, text) {
    const pct = Math.max(0, Math.min(100, 100 * (p || 0)));
    bar.style.width = `${pct}%`;
    progress.setAttribute('aria-valuenow', pct.toFixed(1));
    progressText.textContent = text;
  }

  function follow(id) {
    currentId = id;
    saveURL();
    clearTimeout(pollTimer);
    jobTitle.textContent = `Study ${id}`;
    setProgress(0, 'waiting…');
    poll();
  }

  async function poll() {
    const id = currentId;
    if (!id) return;
    let job;
    try {
      job = await get(`/jobs/${encodeURIComponent(id)}`);
    } catch (err) {
      status.error(err.status === 404 ? `Study ${id} is not known to this server.` : err.message);
      cancelBtn.disabled = true;
      return;
    }
    if (id !== currentId) return;
    const p = Number(job.progress) || 0;
    const n = job.estimate?.members;
    cancelBtn.disabled = !ACTIVE.has(job.status);
    progress.dataset.status = job.status;
    jobTitle.textContent = `Study ${id}: ${n ?? '?'} ${job.estimate?.model ?? ''} members`;
    if (ACTIVE.has(job.status)) {
      const done = Number.isFinite(n) ? `${Math.round(p * n)} of ${n} members done` : `${(100 * p).toFixed(0)} %`;
      setProgress(p, `${job.status} · ${done} · ${job.message}`);
      pollTimer = setTimeout(poll, 300);
      return;
    }
    setProgress(job.status === 'succeeded' ? 1 : p, `${job.status}: ${job.error || job.message}`);
    if (job.result_available) await showResult(id, job);
    else if (job.status === 'failed') status.error(`Study ${id} failed: ${job.error || job.message}`);
    else status.ok(`Study ${id} ${job.status}: ${job.message}`);
  }

  async function cancel() {
    if (!currentId) return;
    try {
      await post(`/jobs/${encodeURIComponent(currentId)}/cancel`);
      status.ok(`Cancelling study ${currentId}: the remaining members stop…`);
    } catch (err) {
      status.error(err.message);
    }
  }

  async function showResult(id, job) {
    let result;
    let csv;
    try {
      [result, csv] = await Promise.all([
        get(`/jobs/${encodeURIComponent(id)}/result`),
        getText(`/jobs/${encodeURIComponent(id)}/result?format=csv`),
      ]);
    } catch (err) {
      status.error(`The result of study ${id} could not be loaded: ${err.message}`);
      return;
    }
    if (id !== currentId) return;
    last = { id, request: job.params, result, csv };
    stale.clear();
    setEnabled(exportBtns, true);
    render(last);
    const how = result.status === 'succeeded' ? 'done' : result.status;
    (result.status === 'failed' ? status.error : status.ok).call(status, `Study ${id} ${how}: ${result.message}`);
  }

  function render({ id, result, csv }) {
    resultBox.hidden = false;
    resultTitle.textContent = `Result of study ${id} (${result.members_run} members, ${result.model})`;
    const pr = result.probability;
    const [lo, hi] = pr.interval;
    const level = `${fmt(100 * pr.confidence)} %`;
    setChildren(prob,
      'P(success) = ', el('strong', { text: pr.estimate === null ? '—' : fmt(pr.estimate, 3) }),
      pr.estimate === null ? ' (no member ran)' : `, ${level} interval ${fmt(lo, 3)} – ${fmt(hi, 3)} (${pr.interval_method}), ${pr.successes} of ${pr.members} members succeeded`,
      result.status === 'cancelled' ? el('div', { class: 'note', text: result.message }) : null);
    react(probPlot, [{
      type: 'scatter', mode: 'markers', x: [pr.estimate], y: ['P'], name: 'estimate',
      marker: { size: 11, color: '#2d6aa3' },
      error_x: { type: 'data', symmetric: false, array: [hi - (pr.estimate ?? 0)], arrayminus: [(pr.estimate ?? 0) - lo], color: '#2d6aa3', thickness: 2, width: 8 },
      hovertemplate: `P = %{x:.4g} (${level} interval ${fmt(lo, 4)} – ${fmt(hi, 4)})<extra></extra>`,
    }], baseLayout({ height: 110, showlegend: false, hovermode: 'closest', margin: { l: 30, r: 16, t: 8, b: 36 }, xaxis: axis({ range: [0, 1], title: { text: 'success probability [–]' } }), yaxis: axis({ showticklabels: false }) }));
    const failed = Object.entries(result.failures || {}).filter(([, v]) => v > 0);
    setChildren(failuresBox, failed.length
      ? dataTable([{ key: 'criterion', label: 'failed criterion' }, { key: 'members', label: 'members' }], failed.map(([criterion, members]) => ({ criterion, members })), { caption: 'Failures by criterion' })
      : el('p', { class: 'note', text: 'No member failed a criterion.' }));
    renderHistograms(result, csv);
    renderTornado(result);
    setChildren(warnBox, warningsList(result.warnings));
  }

  function limitsOf(result) {
    const st = result.study || {};
    const c = st.criteria || {};
    const wmax = st.base?.control?.omega_max;
    return {
      t_deployed: c.deployed_by != null ? [['deadline', c.deployed_by]] : [],
      omega_hub_min: c.omega_fraction != null && Number.isFinite(wmax) ? [['ω_max × fraction', c.omega_fraction * wmax]] : [],
      torque_peak: c.torque_limit != null ? [['torque limit', c.torque_limit]] : [],
      power_hub_peak: c.power_limit != null ? [['power limit', c.power_limit]] : [],
      taut_fraction_final: c.taut_fraction != null ? [['taut fraction', c.taut_fraction]] : [],
    };
  }

  function renderHistograms(result, csv) {
    const { header, rows: recs } = parseCSV(csv);
    const col = (name) => header.findIndex((h) => h === name || h.startsWith(`${name} [`));
    const ok = col('success');
    const limits = limitsOf(result);
    const divs = [];
    for (const f of FIGURES) {
      const j = col(f.key);
      if (j < 0) continue;
      const pass = [];
      const fail = [];
      for (const r of recs) {
        if (r[j] === '') continue;
        const v = Number(r[j]);
        if (Number.isFinite(v)) (r[ok] === 'True' ? pass : fail).push(v);
      }
      const div = el('div', { id: `d-hist-${f.key}`, class: 'plot', role: 'img', 'aria-label': `Histogram of ${f.key}` });
      divs.push([f, div, pass, fail]);
    }
    setChildren(histGrid, divs.map(([f, div]) => figure(`${f.title} [${f.unit}]`, div)));
    for (const [f, div, pass, fail] of divs) {
      const stats = result.statistics?.[f.key] || {};
      const lines = [['p5', stats.p5, '#777'], ['p50', stats.p50, '#444'], ['p95', stats.p95, '#777']]
        .filter(([, v]) => Number.isFinite(v))
        .map(([name, x, color]) => ({ name, x, color, dash: 'dot' }));
      for (const [name, x] of limits[f.key] || []) lines.push({ name, x, color: '#d62728', dash: 'dash' });
      const layout = baseLayout({
        height: 220, barmode: 'stack', hovermode: 'closest', showlegend: true, margin: { l: 54, r: 12, t: 26, b: 40 },
        xaxis: axis({ title: { text: `${f.key} [${f.unit}]` } }), yaxis: axis({ title: { text: 'members' } }),
        shapes: lines.map((l) => ({ type: 'line', xref: 'x', yref: 'paper', x0: l.x, x1: l.x, y0: 0, y1: 1, line: { color: l.color, width: l.dash === 'dash' ? 2 : 1, dash: l.dash } })),
        annotations: lines.filter((l) => l.dash === 'dash').map((l) => ({ x: l.x, y: 0.98, xref: 'x', yref: 'paper', text: ` ${l.name}`, showarrow: false, xanchor: 'left', yanchor: 'top', bgcolor: 'rgba(255,255,255,0.8)', font: { size: 10, color: l.color } })),
      });
      const bins = { nbinsx: 30 };
      react(div, [
        { type: 'histogram', x: pass, name: 'succeeded', marker: { color: '#2ca02c' }, ...bins },
        { type: 'histogram', x: fail, name: 'failed', marker: { color: '#d62728' }, opacity: 0.8, ...bins },
      ], layout, CONFIG);
    }
  }

  function renderTornado(result) {
    const sens = result.sensitivity || {};
    const outputs = Object.keys(sens.spearman || {});
    const keep = tornadoOutput.value || 'success';
    setChildren(tornadoOutput, outputs.map((o) => el('option', { value: o, text: o })));
    tornadoOutput.value = outputs.includes(keep) ? keep : outputs[0];
    drawTornado(result);
  }

  function drawTornado(result) {
    const sens = result.sensitivity || {};
    const out = tornadoOutput.value;
    const rhos = (sens.spearman?.[out] || []).map((r, i) => ({ input: sens.inputs[i], rho: r.rho, p: r.p_value }));
    rhos.sort((a, b) => Math.abs(a.rho ?? 0) - Math.abs(b.rho ?? 0)); // largest at the top
    react(tornado, [{
      type: 'bar', orientation: 'h', y: rhos.map((r) => r.input), x: rhos.map((r) => r.rho),
      marker: { color: rhos.map((r) => ((r.rho ?? 0) >= 0 ? '#2d6aa3' : '#c0564f')) },
      customdata: rhos.map((r) => r.p), hovertemplate: 'ρ = %{x:.3f} (p %{customdata:.2g})<extra>%{y}</extra>',
    }], baseLayout({ height: Math.max(180, 60 + 34 * rhos.length), hovermode: 'closest', showlegend: false, margin: { l: 150, r: 16, t: 10, b: 44 }, xaxis: axis({ range: [-1, 1], title: { text: `Spearman ρ of ${out} with the input [–]` }, zeroline: true }), yaxis: axis({ automargin: true }) }));
    const most = sens.most_influential?.[out];
    sensNote.textContent = `${most ? `Most influential for ${out}: ${most} (by ${sens.most_influential_by}). ` : ''}${sens.sobol_note || ''}`;
  }
  tornadoOutput.addEventListener('change', () => { if (last) drawTornado(last.result); });

  function exportCSV() {
    if (last) download(`spinweb-dispersion-${last.id}.csv`, last.csv, 'text/csv');
  }
  function exportJSON() {
    if (last) download(`spinweb-dispersion-${last.id}.json`, JSON.stringify({ request: last.request, result: last.result }, null, 1));
  }

  form.loadURL(params);
  renderRows();
  const defaultRows = JSON.stringify(DEFAULT_ROWS);
  let shown = false;
  return {
    urlEntries: () => {
      const out = form.urlEntries();
      if (JSON.stringify(rows) !== defaultRows) out.push(['d.rows', JSON.stringify(rows)]);
      if (currentId) out.push(['d.job', currentId]);
      return out;
    },
    onShow() {
      if (!shown && currentId) follow(currentId);
      shown = true;
      for (const d of resultBox.querySelectorAll('.plot')) if (d.data) window.Plotly.Plots.resize(d);
    },
  };
}
