// FE panel: submit an explicit-dynamics job, follow its progress, compare with the analytical
// model for the same input, explain its verdicts, show its numerical error, and animate the
// web in 3D (cables coloured taut or slack) from the result's snapshots.
import { get, getText, post } from './api.js';
import { ROWS, SUMMARY_COLUMNS } from './analytical.js';
import { Form, PI10, controlFields, matchPreset, simulationFields, systemFields } from './form.js';
import { button, buttons, dataTable, scaffold, setEnabled, statusLine, warningsList } from './layout.js';
import { CONFIG, baseLayout, react, stacked } from './plots.js';
import { TimeLeft, debounce, download, duration, el, fmt, seriesCSV, setChildren } from './util.js';

/* global Plotly */

const FE_COLOR = '#1f77b4';
const AN_COLOR = '#d62728';
const ACTIVE = new Set(['queued', 'running']);
const ENDED = new Set(['failed', 'cancelled']);

// values relative to the server's FE defaults (GET /fe/defaults)
export const FE_PRESETS = {
  fig12: { name: 'Fig. 12/13 — one step, droop 126 N m', values: {} },
  fig7: { name: 'Fig. 7 — uncontrolled arms', values: { 'control.law': 'none', 'simulation.omega_0': PI10, deployment: 'arms' } },
  fig10: { name: 'Fig. 10 — two steps, release at 90 s', values: { deployment: 'two_step', release_time: '90' } },
  fig10b: { name: 'Fig. 10 — steps 1 + 2* (1260 N m, 0.125)', values: { deployment: 'two_step', release_time: '90', 'release.enabled': 'true' } },
  quick: { name: 'Quick look — 10 m mesh, 120 s', values: { mesh_width: '10', 'simulation.t_end': '120', 'simulation.samples': '241', snapshots: '40' } },
};

// form field <- path in GET /fe/defaults
const DEFAULT_KEYS = [
  'simulation.t_end', 'simulation.samples', 'mesh_width', 'arm_elements', 'cable.youngs_modulus',
  'cable.density', 'damping', 'mass_damping', 'contact_friction', 'snapshots',
];

const DIAG_ROWS = [
  { key: 'taut_fraction', title: 'taut [–]', unit: '' },
  { key: 'corner_radius', title: 'R<sub>c</sub> [m]', unit: 'm' },
  { key: 'kinetic_energy', title: 'K [J]', unit: 'J' },
  { key: 'strain_energy', title: 'U [J]', unit: 'J' },
  { key: 'angular_momentum', title: 'h [kg m²/s]', unit: 'kg m²/s' },
];
export const BALANCE_ROWS = [
  { key: 'energy_balance', title: 'energy<br>balance [–]', unit: '' },
  { key: 'momentum_balance', title: 'momentum<br>balance [–]', unit: '' },
];

const TAUT_TOL = 2e-4; // chord >= (1 - TAUT_TOL) l0: straight to the snapshots' 0.1 mm rounding
const WEB_COLORS = { taut: '#1f6fc1', slack: '#e8891c', hub: '#8a8f98' };

function jobsStore() {
  try { return JSON.parse(localStorage.getItem('spinweb.jobs') || '{}'); } catch { return {}; }
}
function remember(id, entry) {
  const all = jobsStore();
  all[id] = entry;
  const ids = Object.keys(all);
  for (const old of ids.slice(0, Math.max(0, ids.length - 50))) delete all[old];
  try { localStorage.setItem('spinweb.jobs', JSON.stringify(all)); } catch { /* full or unavailable */ }
}

function dropNulls(o) {
  if (Array.isArray(o) || o === null || typeof o !== 'object') return o;
  return Object.fromEntries(Object.entries(o).filter(([, v]) => v !== null).map(([k, v]) => [k, dropNulls(v)]));
}

function at(obj, path) {
  return path.split('.').reduce((o, k) => (o && typeof o === 'object' ? o[k] : undefined), obj);
}

/** A default as the form writes it: 180000000000 -> "1.8e11", null -> "". */
function rawOf(v) {
  if (v === null || v === undefined) return '';
  if (typeof v === 'number' && Math.abs(v) >= 1e6) return v.toExponential().replace('e+', 'e');
  return String(v);
}

const DEPLOYMENT_HELP = {
  one_step: 'the whole folded web, released at once',
  two_step: 'the arms first (web held folded), the web released at t_r',
  arms: 'only the arm chains: compare with the analytical model',
};
const DEPLOYMENT_TEXT = { one_step: 'one step', two_step: 'two steps', arms: 'arms only' };

// the damping and contact settings, named in a case when they differ from the defaults
const SETTING_TEXT = [['damping', 'ζ'], ['mass_damping', 'c', '1/s'], ['contact_friction', 'μ']];

/**
 * What a job runs, in a line: "one step · w 2.5 m · 300 s · droop 126 N m, ω_max 0.3142",
 * then the damping and contact settings that differ from `defaults` (when known).
 */
export function caseText(kind, p, defaults = null) {
  if (!p) return '…';
  if (kind === 'sizing') return `sizing · ${(p.omega_max || []).length} × ${(p.hub_radius || []).length} cells`;
  if (kind === 'fe_ensemble') return `ensemble of ${p.members ?? 8} · ${caseText('fe', p.fe, defaults)}`;
  const parts = [DEPLOYMENT_TEXT[p.deployment || 'one_step'] || p.deployment];
  if (p.deployment === 'two_step' && p.release_time != null) parts[0] += `, release ${fmt(p.release_time)} s`;
  parts.push(p.deployment === 'arms' ? `${p.arm_elements ?? 'default'} elements/arm` : `w ${p.mesh_width ?? 'default'} m`);
  if (p.simulation?.t_end != null) parts.push(`${fmt(p.simulation.t_end)} s`);
  const c = p.control || {};
  if (c.law === 'droop') parts.push(`droop ${fmt(c.torque_max)} N m, ω_max ${fmt(c.omega_max)}`);
  else if (c.law === 'spin_up') parts.push(`spin-up to ${fmt(c.omega_max)} in ${fmt(c.ramp_time)} s`);
  else if (c.law === 'scheduled') parts.push(`${fmt(c.torque)} N m to ${fmt(c.until_fraction)} H`);
  else if (c.law) parts.push(c.law === 'none' ? 'no control' : c.law);
  if (defaults) {
    const set = SETTING_TEXT.filter(([k]) => k in p && p[k] !== defaults[k])
      .map(([k, sym, unit]) => (p[k] === null ? `${sym} sticking` : `${sym} ${fmt(p[k])}${unit ? ` ${unit}` : ''}`));
    if (set.length) parts.push(set.join(', '));
  }
  return parts.join(' · ');
}

function explainBox(kind, title, ...body) {
  return el('details', { class: `explain ${kind}`, dataset: { verdict: title.split(/[:(]| at | \d/)[0].trim().toLowerCase() } },
    el('summary', {}, el('strong', { text: title })), ...body);
}

/**
 * What the result's verdicts mean, what the paper reported, and which settings change them.
 * `p`: the validated params (result.inputs), `s`: the summary, `r`: the result.
 */
export function explain(r, p) {
  const s = r.summary || {};
  const out = [];
  const dep = p.deployment || 'one_step';
  const law = p.control?.law;
  const tEnd = p.simulation?.t_end ?? r.t?.[r.t.length - 1];
  const settings = [];
  if (!(p.mass_damping > 0)) settings.push('a mass damping c ≈ 0.02 1/s (Mass damping) damps the slow flapping that keeps a deployed web slack');
  if (p.contact_friction === null || p.contact_friction === undefined) settings.push('a Coulomb hub friction μ ≈ 0.3 (Hub friction) lets slack web slide off the hub; the sticking contact (empty) carries it round and winds it back');
  if (!(p.damping > 0)) settings.push('a stiffness damping ζ = 0.05 (Damping) stops the slack/taut chatter of undamped cables');
  if (r.status === 'failed') {
    out.push(explainBox('', `Failed: ${r.message || 'the run stopped'}`,
      el('p', { text: 'An instability stops a run when the state becomes non-finite or the energy exceeds 1.5 × (initial energy + torque work): the numbers after it would not be physics. The series up to the stop are shown.' }),
      el('p', { text: 'What changes it: damping ζ = 0.05, a smaller CFL factor (cfl in the request), a finer mesh for very short elements near the hub.' })));
  }
  if (r.status === 'cancelled') {
    out.push(explainBox('', 'Cancelled: partial series', el('p', { text: `${r.message || ''} The graphs show the run up to there; the verdicts below are of that part.` })));
  }
  if (s.deployed === true) {
    out.push(explainBox('ok', 'Deployed',
      el('p', { text: `At t_end the corners are at ${fmt(s.corner_radius_final)} m of the flat web's ${fmt(s.corner_radius_deployed)} m (S/√2) and ${fmt(100 * s.taut_fraction_final, 3)} % of the cables are taut (criterion: ≥ 95 % and ≥ 90 %).` })));
  } else if (s.deployed === false) {
    const frac = s.corner_radius_deployed ? (100 * s.corner_radius_final) / s.corner_radius_deployed : null;
    const paper = {
      one_step: law === 'none'
        ? 'The paper: an uncontrolled deployment of this web is not possible (Fig. 7).'
        : 'The paper (Figs. 12-13, droop 126 N m, π/10 rad/s): the corner tethers are out at 100 s and the web is satisfactorily in tension near 200 s.',
      two_step: 'The paper (Figs. 10-11): after the release at 90 s the web was not in tension and sprang back; it stabilised later with ω_h at an unacceptable value.',
      arms: 'The arms-only model has no web surface to tension: the verdict is about the arms reaching 95 % of the corner radius with their cables taut.',
    }[dep];
    const todo = [...settings];
    if (tEnd != null && tEnd < 200 && dep !== 'arms') todo.unshift(`a longer run: t_end = ${fmt(tEnd)} s is short of the ~200 s the paper's web needed to tension`);
    if (law === 'none') todo.unshift('a control torque (droop): without one the hub reverses and the arms coil back');
    out.push(explainBox('', 'Not deployed',
      el('p', { text: `"Deployed" means: at t_end the corners are at ≥ 95 % of S/√2 and ≥ 90 % of the cables are taut. Here the corners are at ${fmt(s.corner_radius_final)} m of ${fmt(s.corner_radius_deployed)} m${frac != null ? ` (${fmt(frac, 3)} %)` : ''} and ${fmt(100 * (s.taut_fraction_final ?? 0), 3)} % of the cables are taut.` }),
      el('p', { text: paper }),
      el('p', { text: 'The late tension state of a one-step web is chaotic: ω_0 changed in its ninth digit can move the taut share at 300 s from 0.96 to 0.66, so one run cannot decide it; an ensemble (spinweb fe REQ --ensemble N, or a job of kind fe_ensemble) gives the share of runs that deploy.' }),
      todo.length ? el('p', { text: 'Settings that change it:' }) : null,
      todo.length ? el('ul', {}, ...todo.map((t) => el('li', { text: t }))) : null));
  }
  if (s.hub_reversed) {
    out.push(explainBox('', `Hub reversal at ${fmt(s.t_hub_reversal)} s`,
      el('p', { text: `ω_h changed sign (least ω_h = ${fmt(s.omega_hub_min)} rad/s${s.t_omega_hub_min != null ? ` at ${fmt(s.t_omega_hub_min)} s` : ''}): the arms coiling off took more angular momentum than the torque gave the hub. A hub turning backwards winds the trailing arms back on.` }),
      el('p', { text: law === 'none'
        ? 'The paper: uncontrolled, the hub reverses and the arms coil back (Figs. 7-8).'
        : 'The paper\'s one-step and two-step runs with droop 126 N m keep ω_h > 0. With the web\'s mass on the arms this model reverses briefly, and so does the momentum-conserving analytical arm model (lagrange, the dashed line here): 126 N m is not enough for this hub.' }),
      el('p', { text: 'What changes it: a larger stall torque M_max (the Sizing panel finds the least M_max that keeps |ω_h| > ω_max/20 for the arms) or a heavier hub (J_h). A much larger torque winds more of a slack web back (docs/fe.md).' })));
  }
  if (s.nodes_wound_back > 0) {
    const att = r.attached_nodes;
    const attEnd = Array.isArray(att) && att.length ? att[att.length - 1] : null;
    out.push(explainBox('', `Wound ${s.nodes_wound_back} nodes back${s.t_nodes_wound_back != null ? ` (at ${fmt(s.t_nodes_wound_back)} s)` : ''}`,
      el('p', { text: `After t₁ the hub captured ${s.nodes_wound_back} web nodes more than it held at its least since then: slack inner web touched the hub and went round with it.${attEnd != null ? ` At t_end ${fmt(attEnd)} nodes are on the hub (the tied centre included).` : ''}` }),
      el('p', { text: 'The paper reports no wind-back. In this model a first wind-back of 50-300 nodes around 85-105 s, while the expanding web is slack, is usual and comes off again; nodes still on the hub at t_end are web that did not deploy.' }),
      el('p', { text: settings.length ? `What changes it: ${settings.slice(0, 2).join('; ')}.` : 'With hub friction and mass damping set, a lasting wind-back is rare; run an ensemble to see how often.' })));
  }
  for (const box of out.slice(0, 2)) box.open = true; // the first verdicts open, the rest a click away
  return out;
}

/** The largest 1, 2, 2.5 or 5 times a power of ten that is at most x (x > 0). */
function niceStep(x) {
  const k = 10 ** Math.floor(Math.log10(x));
  return [5, 2.5, 2, 1].map((m) => m * k).find((v) => v <= x) || k;
}

/** The H_fe note: where the FE arm length tops out, and what t₁ means for each model. */
function armNote(s, p, an) {
  const H = at(p, 'system.arm_length') ?? (at(p, 'system.web_side') ?? 0) / 2;
  const Hfe = s.arm_length_full ?? s.arm_material;
  if (Hfe == null) return null;
  const f = s.deployed_fraction ?? 0.95;
  const arms = p.deployment === 'arms';
  const text = arms
    ? `The arms-only model's arm is the full H = ${fmt(Hfe)} m, as in the analytical model; t₁ is the first time L_a ≥ ${fmt(f)} H = ${fmt(f * Hfe)} m in both.`
    : `The FE arm length L_a tops out at H_fe = ${fmt(Hfe)} m: S/2 = ${fmt(H)} m less the ${fmt(H - Hfe)} m of web tied to the hub (the centre, out to r_h), while the analytical arm runs to H = ${fmt(H)} m. So the FE t₁ is the first time L_a ≥ ${fmt(f)} H_fe = ${fmt(f * Hfe)} m, the analytical t₁ the first time L ≥ ${fmt(f)} H = ${fmt(f * H)} m${an?.summary?.t_deployed != null ? ` (${fmt(an.summary.t_deployed)} s here)` : ''}.`;
  return el('p', { class: 'note', id: 'f-arm-note', text });
}

export function create(section, { saveURL, params }) {
  const { inputs, results } = scaffold(section, {
    title: 'Finite element model',
    intro: 'The whole web (or its arms) in 3D explicit dynamics, run as a job. Results are overlaid on the analytical model for the same input. The optional fields show the server\'s defaults.',
  });
  const optional = (f) => ({ ...f, def: '', omitEmpty: true, placeholder: 'loading…' });
  const form = new Form({
    prefix: 'f',
    onInput: () => { saveURL(); },
    groups: [
      {
        title: 'Deployment',
        fields: [
          {
            key: 'deployment', label: 'Deployment', unit: '–', def: 'one_step', type: 'select',
            options: [['one_step', 'one step'], ['two_step', 'two steps'], ['arms', 'arms only']],
            helpFn: (r) => DEPLOYMENT_HELP[r.deployment] || '',
          },
          { key: 'release_time', label: 'Web released at', sym: 't<sub>r</sub>', unit: 's', def: '90', when: (r) => r.deployment === 'two_step' },
          { key: 'release.enabled', label: 'Other droop law after release', unit: '–', def: 'false', type: 'checkbox', send: false, when: (r) => r.deployment === 'two_step' },
          { key: 'release_control.torque_max', label: 'Step 2 stall torque', sym: 'M<sub>max</sub>', unit: 'N m', def: '1260', when: (r) => r.deployment === 'two_step' && r['release.enabled'] === 'true' },
          { key: 'release_control.omega_max', label: 'Step 2 max rate', sym: 'ω<sub>max</sub>', unit: 'rad/s', def: '0.125', when: (r) => r.deployment === 'two_step' && r['release.enabled'] === 'true' },
        ],
      },
      { title: 'System', fields: systemFields() },
      { title: 'Control', fields: controlFields() },
      { title: 'Simulation', fields: simulationFields({ noInitialLength: true }).map((f) => (f.key === 'simulation.t_end' || f.key === 'simulation.samples' ? optional(f) : f)) },
      {
        title: 'Mesh and cables',
        fields: [
          optional({ key: 'mesh_width', label: 'Mesh width', sym: 'w', unit: 'm', when: (r) => r.deployment !== 'arms', help: 'S / w must be an even integer' }),
          optional({ key: 'arm_elements', label: 'Elements per arm', unit: '–', type: 'int', when: (r) => r.deployment === 'arms' }),
          optional({ key: 'cable.youngs_modulus', label: 'Young\'s modulus', sym: 'E<sub>ca</sub>', unit: 'Pa' }),
          optional({ key: 'cable.density', label: 'Cable density', sym: 'ρ<sub>ca</sub>', unit: 'kg/m³' }),
          optional({ key: 'damping', label: 'Damping', sym: 'ζ', unit: '–', help: 'fraction of critical at the top mesh frequency' }),
          optional({ key: 'mass_damping', label: 'Mass damping', sym: 'c', unit: '1/s', help: 'of the motion relative to the web\'s rigid rotation: damps its slow flapping and shearing' }),
          // empty sends null: the sticking contact (an absent field would be the default)
          { key: 'contact_friction', label: 'Hub friction', sym: 'μ', unit: '–', def: '', optional: true, placeholder: 'sticks', help: 'Coulomb friction of web the hub re-captures; empty: it sticks' },
          optional({ key: 'snapshots', label: '3D snapshots', unit: '–', type: 'int' }),
        ],
      },
    ],
  });
  const preset = el('select', { id: 'f-preset' },
    el('option', { value: '', text: 'Custom inputs' }),
    ...Object.entries(FE_PRESETS).map(([k, p]) => el('option', { value: k, text: p.name })));
  preset.addEventListener('change', () => {
    const p = FE_PRESETS[preset.value];
    if (p) { form.reset(p.values); loadDefaults(); saveURL(); }
  });
  const syncPreset = () => { preset.value = matchPreset(form, FE_PRESETS); };
  form.element.addEventListener('input', syncPreset);
  form.element.addEventListener('change', syncPreset);
  const submitBtn = button('Submit FE job', null, { primary: true, type: 'submit', id: 'f-submit', disabled: true });
  const estimateBox = el('div', { class: 'estimate', id: 'f-estimate', 'aria-live': 'polite', text: 'Loading the FE defaults…' });
  form.element.append(buttons(submitBtn), estimateBox);
  inputs.append(el('div', { class: 'preset' }, el('label', { for: 'f-preset', text: 'Paper case' }), preset), form.element);

  // results side
  const status = statusLine();
  const bar = el('div', { class: 'bar' });
  const progress = el('div', { class: 'progress', id: 'f-progress', role: 'progressbar', 'aria-valuemin': '0', 'aria-valuemax': '100', 'aria-valuenow': '0', 'aria-label': 'FE job progress' }, bar);
  const progressText = el('div', { class: 'progress-text', id: 'f-progress-text', 'aria-live': 'polite' });
  const cancelBtn = button('Cancel job', () => cancel(currentId), { id: 'f-cancel', cls: 'danger' });
  cancelBtn.disabled = true;
  const jobTitle = el('span', { id: 'f-job-title', text: 'No job yet.' });
  const jobBox = el('div', { class: 'job-box' }, el('div', { class: 'job-head' }, jobTitle, cancelBtn), progress, progressText);
  const jobsTable = el('div', { class: 'jobs', id: 'f-jobs' });
  const resultTitle = el('h3', { id: 'f-result-title' });
  const explainBoxEl = el('div', { id: 'f-explain' });
  const plot = el('div', { id: 'f-plot', class: 'plot plot-stacked', role: 'img', 'aria-label': 'FE result against the analytical model' });
  const diag = el('div', { id: 'f-plot-diag', class: 'plot', role: 'img', 'aria-label': 'FE diagnostics' });
  const balance = el('div', { id: 'f-plot-balance', class: 'plot', role: 'img', 'aria-label': 'Energy and angular momentum balance of the FE run' });
  const balanceNote = el('p', { class: 'note', id: 'f-balance-note' });
  const summary = el('div', { class: 'summary' });
  const anim = el('div', { id: 'f-plot-3d', class: 'plot plot-3d', role: 'img', 'aria-label': '3D view of the web, cables coloured taut or slack' });
  const webLegend = el('ul', { class: 'runs legend', id: 'f-web-legend', 'aria-label': 'Cable states' });
  const playBtn = button('▶ Play', () => toggle(), { id: 'f-play' });
  const slider = el('input', { type: 'range', id: 'f-slider', min: '0', max: '0', value: '0', step: '1', 'aria-label': 'Snapshot time' });
  const timeLabel = el('output', { id: 'f-time', for: 'f-slider', text: 't = — s' });
  const animControls = el('div', { class: 'anim-controls' }, playBtn, slider, timeLabel);
  const exportBtns = [
    button('Export JSON', () => exportResult('json'), { id: 'f-export-json', title: 'The job\'s params and result' }),
    button('Export CSV', () => exportResult('csv'), { id: 'f-export-csv', title: 'The FE time series' }),
  ];
  setEnabled(exportBtns, false, 'Nothing to export yet: load a finished job first.');
  const resultBox = el('div', { class: 'fe-result', hidden: true },
    resultTitle, explainBoxEl,
    el('h3', { text: 'Web deployment in 3D' }), webLegend, anim, animControls,
    el('h3', { text: 'FE (solid) against the analytical model (dashed)' }), plot,
    el('h3', { text: 'Summary' }), summary,
    el('h3', { text: 'Numerical error: energy and angular momentum balance' }), balanceNote, balance,
    el('h3', { text: 'FE diagnostics' }), diag);
  results.append(status.node, jobBox,
    el('details', { class: 'job-list', open: true }, el('summary', { text: 'Jobs' }), jobsTable,
      buttons(button('Refresh list', () => refreshList(), { id: 'f-refresh' }))),
    resultBox, buttons(...exportBtns));

  let currentId = params.get('fe.job') || null;
  const serverParams = new Map(); // job id -> params, from GET /jobs/{id}
  const fetching = new Set();
  let pollTimer = null;
  let listTimer = null;
  let shown = false;
  let track = null; // TimeLeft of the job followed
  let result = null;
  let frames = null;
  let frame = 0;
  let playing = null;
  let defaultsFor = null; // the deployment whose defaults the form holds
  const defaultsOf = new Map(); // deployment -> GET /fe/defaults
  const caseOf = (kind, p) => caseText(kind, p, p ? defaultsOf.get((kind === 'fe_ensemble' ? p.fe : p)?.deployment || 'one_step') : null);
  let pendingURL = params; // applied once the defaults are there
  let lastJobs = [];

  // -- defaults: the server's, never the page's own copies --------------------------------
  async function loadDefaults() {
    const dep = form.get('deployment') || 'one_step';
    if (dep === defaultsFor) return;
    let d;
    try {
      d = await get(`/fe/defaults?deployment=${encodeURIComponent(dep)}`);
    } catch (err) {
      estimateBox.className = 'estimate bad';
      estimateBox.textContent = `The FE defaults could not be loaded (${err.message}); the form cannot submit.`;
      return;
    }
    defaultsOf.set(dep, d);
    if ((form.get('deployment') || 'one_step') !== dep) return; // changed meanwhile
    const values = {};
    for (const k of DEFAULT_KEYS) values[k] = rawOf(at(d, k));
    form.setDefaults(values);
    for (const k of DEFAULT_KEYS) {
      const f = form.byKey.get(k);
      form.inputs.get(k).placeholder = k === 'contact_friction' ? (values[k] === '' ? 'sticks' : 'empty: sticks') : `default ${values[k]}`;
      if (k === 'contact_friction') f.help = `Coulomb friction of web the hub re-captures; empty: it sticks${values[k] === '' ? ' (the default)' : ''}`;
    }
    defaultsFor = dep;
    if (pendingURL) {
      const p = pendingURL;
      pendingURL = null;
      form.loadURL(p);
      if ((form.get('deployment') || 'one_step') !== dep) { loadDefaults(); return; }
    }
    syncPreset();
    submitBtn.disabled = false;
    saveURL();
    estimate();
  }

  // -- the cost estimate of what the form holds ------------------------------------------
  let estSeq = 0;
  async function estimateNow() {
    if (defaultsFor === null) return;
    const seq = ++estSeq;
    const body = requestBody();
    try {
      const res = await post('/jobs/estimate', { kind: 'fe', params: body });
      if (seq !== estSeq) return;
      const e = res.estimate;
      estimateBox.className = 'estimate';
      estimateBox.textContent = `${e.nodes} nodes · ${e.elements} elements · ${e.steps} steps of ${fmt(e.time_step * 1000, 3)} ms · about ${duration(e.wall_time_estimate)} of one worker (kernel estimate; compile and output add a few seconds)`;
    } catch (err) {
      if (seq !== estSeq) return;
      estimateBox.className = 'estimate bad';
      if (err.status === 422) {
        const d = err.fieldErrors;
        estimateBox.textContent = `Not submittable: ${d.map((x) => `${(x.loc || []).filter((q) => q !== 'body' && q !== 'params').join('.') || 'params'}: ${x.msg}`).join('; ')}`;
      } else estimateBox.textContent = `No estimate: ${err.message}`;
    }
  }
  const estimate = debounce(estimateNow, 400);
  form.element.addEventListener('input', () => estimate());
  form.element.addEventListener('change', (e) => {
    if (e.target?.name === 'deployment') loadDefaults();
    estimate();
  });

  function requestBody() {
    const body = form.body();
    if (body.release_control) body.release_control.law = 'droop';
    if (body.deployment !== 'two_step') delete body.release_time;
    return body;
  }

  async function submit() {
    if (defaultsFor === null) return;
    const body = requestBody();
    form.clearErrors();
    submitBtn.disabled = true;
    status.busy('Submitting…');
    try {
      const job = await post('/jobs', { kind: 'fe', params: body });
      remember(job.id, { params: body, submitted: Date.now(), label: preset.value ? FE_PRESETS[preset.value].name : '' });
      serverParams.set(job.id, body);
      status.ok(`Job ${job.id} submitted.`);
      follow(job.id);
      refreshList();
    } catch (err) {
      if (err.status === 422) {
        form.showServerErrors(err.fieldErrors);
        status.error('The server rejected some inputs: see the messages at the fields. The result shown below (if any) is of the job named in its heading.');
      } else if (err.status === 404 || err.status === 405) {
        status.error(`This server has no jobs API yet (POST /api/v1/jobs answered HTTP ${err.status}); FE runs need it.`);
      } else status.error(err.message);
    } finally {
      submitBtn.disabled = false;
    }
  }
  form.element.addEventListener('submit', (e) => { e.preventDefault(); submit(); });

  function follow(id) {
    currentId = id;
    track = null;
    saveURL();
    clearTimeout(pollTimer);
    resultBox.hidden = true;
    setEnabled(exportBtns, false, 'Nothing to export yet: the job has not finished.');
    stop();
    jobTitle.textContent = `Job ${id}`;
    setProgress(0, 'waiting…');
    poll();
  }

  function setProgress(p, text) {
    const pct = Math.max(0, Math.min(100, 100 * (p || 0)));
    bar.style.width = `${pct}%`;
    progress.setAttribute('aria-valuenow', pct.toFixed(1));
    progressText.textContent = text;
  }

  async function poll() {
    const id = currentId;
    if (!id) return;
    let job;
    try {
      job = await get(`/jobs/${encodeURIComponent(id)}`);
    } catch (err) {
      status.error(err.status === 404 ? `Job ${id} is not known to this server.` : err.message);
      cancelBtn.disabled = true;
      return;
    }
    if (id !== currentId) return;
    if (job.params) serverParams.set(id, job.params);
    jobTitle.textContent = `Job ${id}: ${caseOf(job.kind, job.params)}`;
    const p = Number(job.progress) || 0;
    const est = Number(job.estimate?.wall_time_estimate);
    const msg = job.message && !/^queued/i.test(job.message) ? ` · ${job.message}` : '';
    cancelBtn.disabled = !ACTIVE.has(job.status);
    progress.dataset.status = job.status;
    if (job.status === 'running') {
      const now = performance.now() / 1000;
      if (!track) track = new TimeLeft();
      track.observe(p, now);
      const left = track.left(p, now);
      let eta = p > 0 ? 'measuring the rate…' : 'starting (loading the kernels, building the model)…';
      if (Number.isFinite(left)) eta = `about ${duration(left)} left`;
      else if (Number.isFinite(est) && est > 0) eta = `${eta} · about ${duration(est * (1 - p))} of kernel time left (server estimate)`;
      setProgress(p, `${(100 * p).toFixed(0)} % · ${eta}${msg}`);
    } else if (job.status === 'queued') {
      setProgress(p, `queued, waiting for a worker…${Number.isFinite(est) && est > 0 ? ` (run time about ${duration(est)})` : ''}`);
    } else if (job.status === 'succeeded') {
      setProgress(1, `done${job.started_at && job.finished_at ? ` in ${duration((Date.parse(job.finished_at) - Date.parse(job.started_at)) / 1000)}` : ''}`);
      status.ok(`Job ${id} succeeded; loading the result…`);
      refreshList();
      await showResult(id);
      return;
    } else {
      const why = job.error ? `: ${typeof job.error === 'string' ? job.error : JSON.stringify(job.error)}` : '';
      setProgress(p, `${job.status}${why}`);
      if (job.status === 'failed') status.error(`Job ${id} failed${why || '.'}`);
      else status.ok(`Job ${id} ${job.status}.`);
      refreshList();
      if (job.result_available) await showResult(id, { partial: true });
      return;
    }
    pollTimer = setTimeout(poll, 300);
  }

  async function cancel(id) {
    if (!id) return;
    try {
      await post(`/jobs/${encodeURIComponent(id)}/cancel`);
      status.ok(`Cancelling job ${id}…`);
    } catch (err) {
      status.error(err.message);
    }
    refreshList();
  }

  // the case of jobs this page did not submit: their params, once
  async function fetchParams(jobs) {
    const need = jobs.filter((j) => !serverParams.has(j.id) && !fetching.has(j.id)).slice(0, 20);
    if (!need.length) return;
    for (const j of need) fetching.add(j.id);
    await Promise.all(need.map(async (j) => {
      const stored = jobsStore()[j.id]?.params;
      if (stored) { serverParams.set(j.id, stored); return; }
      try { serverParams.set(j.id, (await get(`/jobs/${encodeURIComponent(j.id)}`)).params); } catch { /* gone */ }
    }));
    for (const j of need) fetching.delete(j.id);
    renderList(lastJobs);
  }

  async function refreshList() {
    clearTimeout(listTimer);
    let list;
    try {
      list = await get('/jobs?limit=20');
    } catch (err) {
      jobsTable.replaceChildren(el('p', { class: 'note', text: err.status === 404 || err.status === 405 ? 'This server has no jobs API yet.' : err.message }));
      return;
    }
    lastJobs = (list.data || list.jobs || []).filter((j) => !j.kind || j.kind === 'fe' || j.kind === 'sizing');
    renderList(lastJobs);
    fetchParams(lastJobs);
    if (lastJobs.some((j) => ACTIVE.has(j.status)) && !section.hidden) listTimer = setTimeout(refreshList, 2000);
  }

  function created(iso) {
    if (!iso) return '';
    const d = new Date(iso);
    const today = new Date().toDateString() === d.toDateString();
    return today ? d.toLocaleTimeString() : d.toLocaleString();
  }

  function renderList(jobs) {
    if (!jobs.length) {
      jobsTable.replaceChildren(el('p', { class: 'note', text: 'No jobs yet.' }));
      return;
    }
    jobsTable.replaceChildren(dataTable([
      { key: 'id', label: 'job', value: (j) => el('code', { text: String(j.id).slice(0, 8), title: j.id }) },
      { key: 'case', label: 'case', value: (j) => caseOf(j.kind, serverParams.get(j.id)) },
      { key: 'created_at', label: 'created', value: (j) => created(j.created_at) },
      { key: 'status', label: 'status', value: (j) => el('span', { class: `badge ${j.status}`, text: j.status === 'running' ? `running ${(100 * (Number(j.progress) || 0)).toFixed(0)} %` : j.status }) },
      {
        key: 'actions', label: '', value: (j) => {
          let show = null;
          if (j.kind !== 'sizing') {
            let text = 'Follow';
            if (j.status === 'succeeded') text = 'Show';
            else if (ENDED.has(j.status)) text = j.result_available ? 'Show partial' : 'Details';
            show = el('button', { type: 'button', class: 'small', text, 'aria-label': `${text} job ${j.id}`, onclick: () => follow(j.id) });
          }
          return el('span', { class: 'row-buttons' }, show,
            ACTIVE.has(j.status) ? el('button', { type: 'button', class: 'small danger', text: 'Cancel', 'aria-label': `Cancel job ${j.id}`, onclick: () => cancel(j.id) }) : null);
        },
      },
    ], jobs, { rowClass: (j) => (j.id === currentId ? 'current' : ''), cards: true }));
  }

  function analyticalRequest(id) {
    const stored = jobsStore()[id];
    const p = serverParams.get(id) || stored?.params || dropNulls(result?.inputs || {});
    if (!p.system || !p.control) return null;
    const sim = { ...(p.simulation || {}) };
    delete sim.initial_length;
    return { system: dropNulls(p.system), control: dropNulls(p.control), simulation: dropNulls(sim) };
  }

  async function showResult(id, { partial = false } = {}) {
    try {
      result = await get(`/jobs/${encodeURIComponent(id)}/result`);
    } catch (err) {
      status.error(`The result of job ${id} could not be loaded: ${err.message}`);
      return;
    }
    if (id !== currentId) return;
    let an = null;
    const req = analyticalRequest(id);
    if (req) {
      try { an = await post('/analytical/simulate', req); } catch (err) { status.error(`Analytical comparison failed: ${err.message}`); }
    }
    const p = result.inputs || serverParams.get(id) || {};
    const s = result.summary || {};
    resultBox.hidden = false;
    setChildren(resultTitle, `${partial ? 'Partial result' : 'Result'} of job ${id}: ${caseOf('fe', p)}`);
    setChildren(explainBoxEl, ...explain(result, p), armNote(s, p, an));
    const runs = [{ name: 'FE', color: FE_COLOR, data: result, width: 2 }];
    if (an) runs.push({ name: 'analytical', color: AN_COLOR, dash: 'dash', data: an });
    stacked(plot, ROWS, runs, { height: 112 });
    stacked(diag, DIAG_ROWS, [{ name: 'FE', color: FE_COLOR, data: result }].concat(an ? [{ name: 'analytical', color: AN_COLOR, dash: 'dash', data: { t: an.t, angular_momentum: an.angular_momentum, kinetic_energy: an.kinetic_energy } }] : []), { height: 100 });
    renderBalance(s);
    const H = at(p, 'system.arm_length') ?? (at(p, 'system.web_side') ?? 0) / 2;
    const columns = [
      { key: 'model', label: 'model', value: (r) => r.name },
      { key: 'arm', label: 'full arm H', unit: 'm', value: (r) => r.H },
      ...SUMMARY_COLUMNS.map((c) => ({ ...c, value: c.value ? (r) => c.value(r.s) : (r) => r.s[c.key] })),
      { key: 'energy_balance_max', label: 'energy balance, max', unit: '–', value: (r) => r.s.energy_balance_max ?? '—' },
      { key: 'momentum_balance_max', label: 'momentum balance, max', unit: '–', value: (r) => r.s.momentum_balance_max ?? '—' },
    ];
    setChildren(summary, dataTable(columns,
      [{ name: 'FE', s, H: s.arm_length_full ?? s.arm_material }].concat(an ? [{ name: 'analytical', s: an.summary || {}, H }] : []),
      { cards: true }),
    el('h4', { text: 'FE warnings' }), warningsList(result.warnings));
    setEnabled(exportBtns, true);
    status.ok(`Job ${id}: ${result.message || 'done'}${an ? '' : ' (no analytical comparison)'}`);
    setupAnimation();
  }

  function renderBalance(s) {
    const has = BALANCE_ROWS.filter((row) => Array.isArray(result[row.key]));
    if (!has.length) {
      if (balance.data) Plotly.purge(balance);
      balance.hidden = true;
      balanceNote.textContent = 'This result has no energy_balance or momentum_balance series (an FE result from a server before they were added).';
      return;
    }
    balance.hidden = false;
    const fmtMax = (v) => (v == null ? '—' : fmt(v, 3));
    balanceNote.textContent = `Relative errors of the run (0 is exact): energy (kinetic + strain + dissipated − initial − torque work) and angular momentum (L_z − L_z(0) − ∫M dt), each over its scale. Largest: energy ${fmtMax(s.energy_balance_max)}, momentum ${fmtMax(s.momentum_balance_max)}; the warnings name any above the threshold.`;
    stacked(balance, has, [{ name: 'FE', color: FE_COLOR, data: result }], { height: 100 });
  }

  // -- 3D view ------------------------------------------------------------------------------
  function setupAnimation() {
    const snaps = result.snapshots || {};
    const elements = snaps.elements || result.elements || [];
    const times = snaps.times || [];
    const positions = snaps.positions || [];
    if (!positions.length || !elements.length) {
      if (anim.data) Plotly.purge(anim);
      anim.replaceChildren(el('p', { class: 'note', text: 'This result has no snapshots (snapshots = 0).' }));
      animControls.hidden = true;
      webLegend.replaceChildren();
      return;
    }
    animControls.hidden = false;
    const p = result.inputs || {};
    const rh = at(p, 'system.hub_radius') || serverParams.get(currentId)?.system?.hub_radius || 0;
    // rest length of every element: the mesh width w (web), H / arm_elements (arms only)
    const S = at(p, 'system.web_side') || 0;
    const H = at(p, 'system.arm_length') ?? S / 2;
    const l0 = p.deployment === 'arms' ? H / (p.arm_elements || 40) : p.mesh_width;
    let R = 1;
    let Z = 0;
    for (const P of positions) for (const q of P) { R = Math.max(R, Math.abs(q[0]), Math.abs(q[1])); Z = Math.max(Z, Math.abs(q[2])); }
    R *= 1.04;
    const zr = Math.max(Z * 1.1, R * 0.08);
    frames = { times, positions, elements, R, zr, l0, rh };
    const circle = Array.from({ length: 61 }, (_, i) => (2 * Math.PI * i) / 60);
    const line = (name, color, width) => ({ type: 'scatter3d', mode: 'lines', name, line: { color, width }, hoverinfo: 'skip', x: [], y: [], z: [] });
    const data = [
      line('taut', WEB_COLORS.taut, 3),
      line('slack', WEB_COLORS.slack, 2),
      line('on the hub', WEB_COLORS.hub, 2),
      { type: 'scatter3d', mode: 'lines', name: 'hub', line: { color: '#222', width: 5 }, hoverinfo: 'skip', x: circle.map((a) => rh * Math.cos(a)), y: circle.map((a) => rh * Math.sin(a)), z: circle.map(() => 0) },
    ];
    const ax = (range, title, extra = {}) => ({
      range, title: { text: title, font: { size: 11 } }, showbackground: true, backgroundcolor: '#f7f9fc',
      gridcolor: '#dde3ea', zerolinecolor: '#aab', tickfont: { size: 10 }, nticks: 5, ...extra,
    });
    // ticks inside the box only: no label sits at a corner, where the axes' labels would meet
    const inner = (r) => {
      const step = niceStep(r / 2);
      return [-step, 0, step];
    };
    const zAspect = Math.max(0.12, Math.min(0.35, zr / R));
    const layout = baseLayout({
      height: 420, margin: { l: 0, r: 0, t: 0, b: 0 }, showlegend: false, uirevision: 'keep',
      scene: {
        domain: { x: [0, 1], y: [0, 1] },
        xaxis: ax([-R, R], 'x [m]', { tickvals: inner(R) }),
        yaxis: ax([-R, R], 'y [m]', { tickvals: inner(R) }),
        // a flat box has no room for three z labels: 0 only
        zaxis: ax([-zr, zr], 'z [m]', { tickvals: zAspect < 0.3 ? [0] : inner(zr) }),
        aspectmode: 'manual', aspectratio: { x: 1, y: 1, z: zAspect },
        // from above and in front: the flat web fills the frame, the axes' titles in view
        camera: { eye: { x: 0.16, y: -1.04, z: 0.8 }, center: { x: 0, y: 0, z: -0.22 } },
      },
    });
    anim.replaceChildren();
    react(anim, data, layout, { ...CONFIG, responsive: true });
    slider.max = String(times.length - 1);
    slider.value = String(times.length - 1);
    draw(times.length - 1);
  }

  /** Element states at snapshot k: taut (chord >= (1 - TAUT_TOL) l0), slack, on the hub. */
  function states(k) {
    const P = frames.positions[k];
    const hubR = frames.rh * (1 + 1e-3);
    const onHub = (q) => Math.hypot(q[0], q[1]) <= hubR;
    const out = [];
    for (const [a, b] of frames.elements) {
      const pa = P[a];
      const pb = P[b];
      if (!pa || !pb) { out.push(null); continue; }
      if (onHub(pa) && onHub(pb)) { out.push('hub'); continue; }
      const chord = Math.hypot(pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]);
      out.push(chord >= frames.l0 * (1 - TAUT_TOL) ? 'taut' : 'slack');
    }
    return out;
  }

  function draw(k) {
    if (!frames) return;
    frame = k;
    const P = frames.positions[k];
    const st = states(k);
    const seg = { taut: [[], [], []], slack: [[], [], []], hub: [[], [], []] };
    const count = { taut: 0, slack: 0, hub: 0 };
    frames.elements.forEach(([a, b], i) => {
      const s = st[i];
      if (!s) return;
      count[s] += 1;
      const [xs, ys, zs] = seg[s];
      xs.push(P[a][0], P[b][0], null); ys.push(P[a][1], P[b][1], null); zs.push(P[a][2], P[b][2], null);
    });
    const order = ['taut', 'slack', 'hub'];
    Plotly.restyle(anim, { x: order.map((s) => seg[s][0]), y: order.map((s) => seg[s][1]), z: order.map((s) => seg[s][2]) }, [0, 1, 2]);
    const free = count.taut + count.slack;
    const names = {
      taut: `taut ${count.taut}${free ? ` (${fmt((100 * count.taut) / free, 3)} % of the free cables)` : ''}`,
      slack: `slack ${count.slack}`,
      hub: `on the hub ${count.hub}`,
    };
    webLegend.replaceChildren(...order.map((s) => el('li', { dataset: { state: s, count: String(count[s]) } },
      el('span', { class: 'swatch', style: `background:${WEB_COLORS[s]}` }), el('span', { text: names[s] }))),
    el('li', { class: 'note', text: `taut: chord within ${fmt(TAUT_TOL * 100)} % of the rest length ${fmt(frames.l0)} m (from the snapshots, 0.1 mm resolution)` }));
    slider.value = String(k);
    timeLabel.textContent = `t = ${fmt(frames.times[k], 4)} s (${k + 1}/${frames.times.length})`;
  }

  function toggle() {
    if (playing) { stop(); return; }
    if (!frames) return;
    if (frame >= frames.times.length - 1) draw(0);
    playBtn.textContent = '❚❚ Pause';
    playBtn.setAttribute('aria-pressed', 'true');
    playing = setInterval(() => {
      if (frame >= frames.times.length - 1) { stop(); return; }
      draw(frame + 1);
    }, 120);
  }
  function stop() {
    clearInterval(playing);
    playing = null;
    playBtn.textContent = '▶ Play';
    playBtn.setAttribute('aria-pressed', 'false');
  }
  slider.addEventListener('input', () => { stop(); draw(Number(slider.value)); });

  async function exportResult(kind) {
    if (!result || !currentId) { status.error('Nothing to export yet: load a finished job first.'); return; }
    if (kind === 'json') {
      download(`spinweb-fe-${currentId}.json`, JSON.stringify({ job: currentId, params: serverParams.get(currentId) || jobsStore()[currentId]?.params, result }));
    } else {
      let text;
      try { text = await getText(`/jobs/${encodeURIComponent(currentId)}/result?format=csv`); } catch { text = seriesCSV(result); }
      download(`spinweb-fe-${currentId}.csv`, text, 'text/csv');
    }
  }

  // the deployment from the URL first: its defaults are the ones to load
  if (params.has('f.deployment')) form.set('deployment', params.get('f.deployment'));
  loadDefaults();
  return {
    form,
    urlEntries: () => {
      // until the defaults are there, keep the URL's own f.* entries
      const own = pendingURL ? [...pendingURL.entries()].filter(([k]) => k.startsWith('f.')) : form.urlEntries();
      return [...own, ...(currentId ? [['fe.job', currentId]] : [])];
    },
    onShow() {
      refreshList();
      if (!shown) {
        shown = true;
        if (currentId) follow(currentId);
      }
      for (const p of [plot, diag, anim, balance]) if (p.data) Plotly.Plots.resize(p);
    },
  };
}
