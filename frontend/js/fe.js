// FE panel: submit an explicit-dynamics job, follow its progress, compare with the analytical
// model for the same input, and animate the web in 3D from the result's snapshots.
import { get, getText, post } from './api.js';
import { ROWS, SUMMARY_COLUMNS } from './analytical.js';
import { Form, PI10, controlFields, matchPreset, simulationFields, systemFields } from './form.js';
import { button, buttons, dataTable, scaffold, statusLine, warningsList } from './layout.js';
import { CONFIG, baseLayout, react, stacked } from './plots.js';
import { download, duration, el, fmt, seriesCSV, setChildren } from './util.js';

/* global Plotly */

const FE_COLOR = '#1f77b4';
const AN_COLOR = '#d62728';
const ACTIVE = new Set(['queued', 'running']);

export const FE_PRESETS = {
  fig12: { name: 'Fig. 12/13 — one step, droop 126 N m', values: {} },
  fig7: { name: 'Fig. 7 — uncontrolled arms', values: { 'control.law': 'none', 'simulation.omega_0': PI10, deployment: 'arms' } },
  fig10: { name: 'Fig. 10 — two steps, release at 90 s', values: { deployment: 'two_step', release_time: '90' } },
  fig10b: { name: 'Fig. 10 — steps 1 + 2* (1260 N m, 0.125 rad/s)', values: { deployment: 'two_step', release_time: '90', 'release.enabled': 'true' } },
  quick: { name: 'Quick look — 10 m mesh, 120 s', values: { mesh_width: '10', 'simulation.t_end': '120', 'simulation.samples': '241', snapshots: '40' } },
};

const DIAG_ROWS = [
  { key: 'taut_fraction', title: 'taut [–]', unit: '' },
  { key: 'corner_radius', title: 'R<sub>c</sub> [m]', unit: 'm' },
  { key: 'kinetic_energy', title: 'K [J]', unit: 'J' },
  { key: 'strain_energy', title: 'U [J]', unit: 'J' },
  { key: 'angular_momentum', title: 'h [kg m²/s]', unit: 'kg m²/s' },
];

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

export function create(section, { saveURL, params }) {
  const { inputs, results } = scaffold(section, {
    title: 'Finite element model',
    intro: 'The whole web (or its arms) in 3D explicit dynamics, run as a job. Results are overlaid on the analytical model for the same input.',
  });
  const form = new Form({
    prefix: 'f',
    onInput: () => saveURL(),
    groups: [
      {
        title: 'Deployment',
        fields: [
          { key: 'deployment', label: 'Deployment', unit: '–', def: 'one_step', type: 'select', options: [['one_step', 'one step (whole web)'], ['two_step', 'two steps (arms, then web)'], ['arms', 'arms only']] },
          { key: 'release_time', label: 'Web released at', sym: 't<sub>r</sub>', unit: 's', def: '90', when: (r) => r.deployment === 'two_step' },
          { key: 'release.enabled', label: 'Other droop law after release', unit: '–', def: 'false', type: 'checkbox', send: false, when: (r) => r.deployment === 'two_step' },
          { key: 'release_control.torque_max', label: 'Step 2 stall torque', sym: 'M<sub>max</sub>', unit: 'N m', def: '1260', when: (r) => r.deployment === 'two_step' && r['release.enabled'] === 'true' },
          { key: 'release_control.omega_max', label: 'Step 2 max rate', sym: 'ω<sub>max</sub>', unit: 'rad/s', def: '0.125', when: (r) => r.deployment === 'two_step' && r['release.enabled'] === 'true' },
        ],
      },
      { title: 'System', fields: systemFields() },
      { title: 'Control', fields: controlFields() },
      { title: 'Simulation', fields: simulationFields({ noInitialLength: true }) },
      {
        title: 'Mesh and cables',
        fields: [
          { key: 'mesh_width', label: 'Mesh width', sym: 'w', unit: 'm', def: '2.5', when: (r) => r.deployment !== 'arms', help: 'S / w must be an even integer' },
          { key: 'arm_elements', label: 'Elements per arm', unit: '–', def: '40', type: 'int', when: (r) => r.deployment === 'arms' },
          { key: 'cable.youngs_modulus', label: 'Young\'s modulus', sym: 'E<sub>ca</sub>', unit: 'Pa', def: '180e9' },
          { key: 'cable.density', label: 'Cable density', sym: 'ρ<sub>ca</sub>', unit: 'kg/m³', def: '1540' },
          { key: 'damping', label: 'Damping', sym: 'ζ', unit: '–', def: '0.05', help: 'fraction of critical at the top mesh frequency' },
          { key: 'mass_damping', label: 'Mass damping', sym: 'c', unit: '1/s', def: '0', help: 'of the motion relative to the web\'s rigid rotation: damps its slow flapping and shearing' },
          { key: 'contact_friction', label: 'Hub friction', sym: 'μ', unit: '–', def: '', optional: true, placeholder: 'sticks (paper)', help: 'Coulomb friction of web the hub re-captures; empty: it sticks' },
          { key: 'snapshots', label: '3D snapshots', unit: '–', def: '50', type: 'int' },
        ],
      },
    ],
  });
  const preset = el('select', { id: 'f-preset' },
    el('option', { value: '', text: 'Custom inputs' }),
    ...Object.entries(FE_PRESETS).map(([k, p]) => el('option', { value: k, text: p.name })));
  preset.addEventListener('change', () => {
    const p = FE_PRESETS[preset.value];
    if (p) { form.reset(p.values); saveURL(); }
  });
  const syncPreset = () => { preset.value = matchPreset(form, FE_PRESETS); };
  form.element.addEventListener('input', syncPreset);
  form.element.addEventListener('change', syncPreset);
  const submitBtn = button('Submit FE job', null, { primary: true, type: 'submit', id: 'f-submit' });
  form.element.append(buttons(submitBtn));
  inputs.append(el('div', { class: 'preset' }, el('label', { for: 'f-preset', text: 'Paper case' }), preset), form.element);

  // results side
  const status = statusLine();
  const bar = el('div', { class: 'bar' });
  const progress = el('div', { class: 'progress', id: 'f-progress', role: 'progressbar', 'aria-valuemin': '0', 'aria-valuemax': '100', 'aria-valuenow': '0', 'aria-label': 'FE job progress' }, bar);
  const progressText = el('div', { class: 'progress-text', id: 'f-progress-text', 'aria-live': 'polite' });
  const cancelBtn = button('Cancel job', () => cancel(currentId), { id: 'f-cancel', cls: 'danger' });
  cancelBtn.disabled = true;
  const jobBox = el('div', { class: 'job-box' }, el('div', { class: 'job-head' }, el('span', { id: 'f-job-title', text: 'No job yet.' }), cancelBtn), progress, progressText);
  const jobsTable = el('div', { class: 'jobs', id: 'f-jobs' });
  const plot = el('div', { id: 'f-plot', class: 'plot plot-stacked', role: 'img', 'aria-label': 'FE result against the analytical model' });
  const diag = el('div', { id: 'f-plot-diag', class: 'plot', role: 'img', 'aria-label': 'FE diagnostics' });
  const summary = el('div', { class: 'summary' });
  const anim = el('div', { id: 'f-plot-3d', class: 'plot plot-3d', role: 'img', 'aria-label': '3D view of the web' });
  const playBtn = button('▶ Play', () => toggle(), { id: 'f-play' });
  const slider = el('input', { type: 'range', id: 'f-slider', min: '0', max: '0', value: '0', step: '1', 'aria-label': 'Snapshot time' });
  const timeLabel = el('output', { id: 'f-time', for: 'f-slider', text: 't = — s' });
  const animControls = el('div', { class: 'anim-controls' }, playBtn, slider, timeLabel);
  const exportBox = buttons(
    button('Export JSON', () => exportResult('json'), { id: 'f-export-json' }),
    button('Export CSV', () => exportResult('csv'), { id: 'f-export-csv' }),
  );
  const resultBox = el('div', { class: 'fe-result', hidden: true },
    el('h3', { text: 'Web deployment in 3D' }), anim, animControls,
    el('h3', { text: 'FE (solid) against the analytical model (dashed)' }), plot,
    el('h3', { text: 'Summary' }), summary,
    el('h3', { text: 'FE diagnostics' }), diag, exportBox);
  results.append(status.node, jobBox,
    el('details', { class: 'job-list', open: true }, el('summary', { text: 'Jobs' }), jobsTable,
      buttons(button('Refresh list', () => refreshList(), { id: 'f-refresh' }))),
    resultBox);

  let currentId = params.get('fe.job') || null;
  const serverParams = new Map(); // job id -> params, from GET /jobs/{id}
  let pollTimer = null;
  let listTimer = null;
  let shown = false;
  let track = null; // {t0, p0} for the time-left estimate
  let result = null;
  let frames = null;
  let frame = 0;
  let playing = null;

  async function submit() {
    const body = form.body();
    if (body.release_control) body.release_control.law = 'droop';
    if (body.deployment !== 'two_step') delete body.release_time;
    form.clearErrors();
    submitBtn.disabled = true;
    status.busy('Submitting…');
    try {
      const job = await post('/jobs', { kind: 'fe', params: body });
      remember(job.id, { params: body, submitted: Date.now(), label: preset.value ? FE_PRESETS[preset.value].name : '' });
      status.ok(`Job ${job.id} submitted.`);
      follow(job.id);
      refreshList();
    } catch (err) {
      if (err.status === 422) {
        form.showServerErrors(err.fieldErrors);
        status.error('The server rejected some inputs: see the messages at the fields.');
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
    stop();
    document.getElementById('f-job-title').textContent = `Job ${id}`;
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
    const p = Number(job.progress) || 0;
    const est = Number(job.estimate?.wall_time_estimate);
    const msg = job.message && !/^queued/i.test(job.message) ? ` · ${job.message}` : '';
    cancelBtn.disabled = !ACTIVE.has(job.status);
    progress.dataset.status = job.status;
    if (job.status === 'running') {
      const now = performance.now();
      if (!track) track = { t0: now, p0: p };
      const dp = p - track.p0;
      const left = dp > 0.005 ? (((now - track.t0) / 1000) * (1 - p)) / dp : NaN;
      let eta = 'estimating time left…';
      if (Number.isFinite(left)) eta = `about ${duration(left)} left`;
      else if (Number.isFinite(est) && est > 0) eta = `about ${duration(est * (1 - p))} left (server estimate)`;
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
      setProgress(p, `${job.status}${job.error ? `: ${typeof job.error === 'string' ? job.error : JSON.stringify(job.error)}` : ''}`);
      if (job.status === 'failed') status.error(`Job ${id} failed${job.error ? `: ${typeof job.error === 'string' ? job.error : JSON.stringify(job.error)}` : '.'}`);
      else status.ok(`Job ${id} ${job.status}.`);
      refreshList();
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

  async function refreshList() {
    clearTimeout(listTimer);
    let list;
    try {
      list = await get('/jobs?limit=20');
    } catch (err) {
      jobsTable.replaceChildren(el('p', { class: 'note', text: err.status === 404 || err.status === 405 ? 'This server has no jobs API yet.' : err.message }));
      return;
    }
    const jobs = (list.data || list.jobs || []).filter((j) => !j.kind || j.kind === 'fe' || j.kind === 'sizing');
    if (!jobs.length) {
      jobsTable.replaceChildren(el('p', { class: 'note', text: 'No jobs yet.' }));
    } else {
      jobsTable.replaceChildren(dataTable([
        { key: 'id', label: 'job', value: (j) => el('code', { text: String(j.id).slice(0, 12) }) },
        { key: 'kind', label: 'kind', value: (j) => j.kind || '' },
        { key: 'status', label: 'status', value: (j) => el('span', { class: `badge ${j.status}`, text: j.status }) },
        { key: 'progress', label: 'progress', unit: '%', value: (j) => `${(100 * (Number(j.progress) || 0)).toFixed(0)}` },
        { key: 'created_at', label: 'created', value: (j) => (j.created_at ? new Date(j.created_at).toLocaleTimeString() : '') },
        {
          key: 'actions', label: '', value: (j) => el('span', { class: 'row-buttons' },
            j.kind !== 'sizing' ? el('button', { type: 'button', class: 'small', text: j.status === 'succeeded' ? 'Show' : 'Follow', 'aria-label': `Show job ${j.id}`, onclick: () => follow(j.id) }) : null,
            ACTIVE.has(j.status) ? el('button', { type: 'button', class: 'small danger', text: 'Cancel', 'aria-label': `Cancel job ${j.id}`, onclick: () => cancel(j.id) }) : null),
        },
      ], jobs, { rowClass: (j) => (j.id === currentId ? 'current' : '') }));
    }
    if (jobs.some((j) => ACTIVE.has(j.status)) && !section.hidden) listTimer = setTimeout(refreshList, 2000);
  }

  function analyticalRequest(id) {
    const stored = jobsStore()[id];
    const p = serverParams.get(id) || stored?.params || dropNulls(result?.inputs || {});
    if (!p.system || !p.control) return null;
    const sim = { ...(p.simulation || {}) };
    delete sim.initial_length;
    return { system: dropNulls(p.system), control: dropNulls(p.control), simulation: dropNulls(sim) };
  }

  async function showResult(id) {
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
    resultBox.hidden = false;
    const runs = [{ name: 'FE', color: FE_COLOR, data: result, width: 2 }];
    if (an) runs.push({ name: 'analytical', color: AN_COLOR, dash: 'dash', data: an });
    stacked(plot, ROWS, runs, { height: 112 });
    stacked(diag, DIAG_ROWS, [{ name: 'FE', color: FE_COLOR, data: result }].concat(an ? [{ name: 'analytical', color: AN_COLOR, dash: 'dash', data: { t: an.t, angular_momentum: an.angular_momentum, kinetic_energy: an.kinetic_energy } }] : []), { height: 100 });
    setChildren(summary, dataTable(
      [{ key: 'model', label: 'model', value: (r) => r.name }, ...SUMMARY_COLUMNS.map((c) => ({ ...c, value: c.value ? (r) => c.value(r.s) : (r) => r.s[c.key] }))],
      [{ name: 'FE', s: result.summary || {} }].concat(an ? [{ name: 'analytical', s: an.summary || {} }] : []),
    ), el('h4', { text: 'FE warnings' }), warningsList(result.warnings));
    status.ok(`Job ${id}: ${result.message || 'done'}${an ? '' : ' (no analytical comparison)'}`);
    setupAnimation();
  }

  function setupAnimation() {
    const snaps = result.snapshots || {};
    const elements = snaps.elements || result.elements || [];
    const times = snaps.times || [];
    const positions = snaps.positions || [];
    if (!positions.length || !elements.length) {
      anim.replaceChildren(el('p', { class: 'note', text: 'This result has no snapshots (snapshots = 0).' }));
      animControls.hidden = true;
      return;
    }
    animControls.hidden = false;
    let R = 1;
    let Z = 0;
    for (const P of positions) for (const q of P) { R = Math.max(R, Math.abs(q[0]), Math.abs(q[1])); Z = Math.max(Z, Math.abs(q[2])); }
    R *= 1.05;
    const zr = Math.max(Z * 1.2, R * 0.15);
    frames = { times, positions, elements, R, zr };
    const rh = result.inputs?.system?.hub_radius || serverParams.get(currentId)?.system?.hub_radius || jobsStore()[currentId]?.params?.system?.hub_radius || 0;
    const circle = Array.from({ length: 61 }, (_, i) => (2 * Math.PI * i) / 60);
    const data = [
      { type: 'scatter3d', mode: 'lines', name: 'web', line: { color: FE_COLOR, width: 2 }, hoverinfo: 'skip', x: [], y: [], z: [] },
      { type: 'scatter3d', mode: 'lines', name: 'hub', line: { color: '#444', width: 5 }, hoverinfo: 'skip', x: circle.map((a) => rh * Math.cos(a)), y: circle.map((a) => rh * Math.sin(a)), z: circle.map(() => 0) },
    ];
    const ax = (range, title) => ({ range, title: { text: title }, showbackground: true, backgroundcolor: '#f7f9fc', gridcolor: '#dde3ea', zerolinecolor: '#aab' });
    const layout = baseLayout({
      height: 440, margin: { l: 0, r: 0, t: 10, b: 0 }, showlegend: false, uirevision: 'keep',
      scene: {
        xaxis: ax([-R, R], 'x [m]'), yaxis: ax([-R, R], 'y [m]'), zaxis: ax([-zr, zr], 'z [m]'),
        aspectmode: 'manual', aspectratio: { x: 1, y: 1, z: Math.max(0.25, Math.min(1, zr / R)) },
        camera: { eye: { x: 0.9, y: -1.3, z: 0.9 } },
      },
    });
    react(anim, data, layout, { ...CONFIG, responsive: true });
    slider.max = String(times.length - 1);
    slider.value = '0';
    draw(0);
  }

  function draw(k) {
    if (!frames) return;
    frame = k;
    const P = frames.positions[k];
    const xs = []; const ys = []; const zs = [];
    for (const [a, b] of frames.elements) {
      const pa = P[a]; const pb = P[b];
      if (!pa || !pb) continue;
      xs.push(pa[0], pb[0], null); ys.push(pa[1], pb[1], null); zs.push(pa[2], pb[2], null);
    }
    Plotly.restyle(anim, { x: [xs], y: [ys], z: [zs] }, [0]);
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

  form.loadURL(params);
  syncPreset();
  return {
    form,
    urlEntries: () => [...form.urlEntries(), ...(currentId ? [['fe.job', currentId]] : [])],
    onShow() {
      refreshList();
      if (!shown) {
        shown = true;
        if (currentId) follow(currentId);
      }
      for (const p of [plot, diag, anim]) if (p.data) Plotly.Plots.resize(p);
    },
  };
}
