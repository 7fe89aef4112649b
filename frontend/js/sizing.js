// Sizing panel: the Fig. 14 torque/power search over (omega_max, r_h), and mission sizing.
import { ApiError, get, post } from './api.js';
import { Form, matchPreset, systemFields } from './form.js';
import { button, buttons, dataTable, scaffold, setEnabled, staleMarker, statusLine, warningsList } from './layout.js';
import { COLORS, CONFIG, axis, baseLayout, loglog, react } from './plots.js';
import { download, el, figure, fmt, recordsCSV, setChildren } from './util.js';

/** metres to millimetres; null (no disc could be sized) stays null. */
const mm = (m) => (m == null ? null : m * 1000);

/* global Plotly */

export const CHARTS = [
  { key: 't_deployed', title: 'Deployment time t<sub>1</sub>', y: 't<sub>1</sub> [s]' },
  { key: 'torque_max', title: 'Least stall torque M<sub>max</sub>', y: 'M<sub>max</sub> [N m]' },
  { key: 'power_hub_peak', title: 'Peak hub power P<sub>h,max</sub>', y: 'P<sub>h,max</sub> [W]' },
  { key: 'power_flywheel_peak', title: 'Peak flywheel power P<sub>f,max</sub>', y: 'P<sub>f,max</sub> [W]' },
];

const LIMIT_TEXT = {
  deployment_time: 'deployment time',
  torque_limit: 'torque limit',
  power_limit: 'power limit',
  flywheel_speed: 'flywheel speed',
  no_solution: 'no solution',
};
const LIMIT_COLORS = {
  feasible: '#2ca02c', deployment_time: '#1f77b4', torque_limit: '#ff7f0e', power_limit: '#9467bd', flywheel_speed: '#d62728', no_solution: '#7f7f7f',
};

const CELL_COLUMNS = [
  { key: 'omega_max', label: 'ω<sub>max</sub>', unit: 'rad/s' },
  { key: 'hub_radius', label: 'r<sub>h</sub>', unit: 'm' },
  { key: 'torque_max', label: 'M<sub>max</sub>', unit: 'N m' },
  { key: 't_deployed', label: 't<sub>1</sub>', unit: 's' },
  { key: 'power_hub_peak', label: 'P<sub>h,max</sub>', unit: 'W' },
  { key: 'power_flywheel_peak', label: 'P<sub>f,max</sub>', unit: 'W' },
  { key: 'power_motor_peak', label: 'P<sub>motor,max</sub>', unit: 'W' },
  { key: 'energy_hub', label: 'E<sub>h</sub>', unit: 'J' },
  { key: 'omega_hub_min', label: 'ω<sub>h,min</sub>', unit: 'rad/s' },
];

// the paper's Fig. 14 uses its printed arm equations; the form's default is lagrange
export const PRESETS = {
  fig14: { name: 'Fig. 14 — the paper\'s arm model', values: { 'system.arm_model': 'paper' } },
};

export function create(section, { saveURL, params }) {
  const { inputs, results } = scaffold(section, {
    title: 'Torque, power and mission sizing',
    intro: 'For each ω_max (= ω_0) and hub radius, the least droop torque M_max that deploys the arms (the paper\'s Fig. 14), and which designs meet a mission\'s limits.',
  });
  const form = new Form({
    prefix: 's',
    onInput: () => saveURL(),
    groups: [
      {
        title: 'Grid',
        fields: [
          { key: 'omega_max', label: 'ω<sub>max</sub> values', unit: 'rad/s', def: '0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1', type: 'list', help: 'comma-separated; pi/10 works' },
          { key: 'hub_radius', label: 'r<sub>h</sub> values', unit: 'm', def: '0.5, 1, 2, 4, 6.3', type: 'list' },
        ],
      },
      { title: 'System (r_h from the grid)', fields: systemFields({}, { hideRadius: true }) },
      {
        title: 'Success criteria',
        fields: [
          { key: 'criteria.deployed_fraction', label: 'Deployed at', sym: 'L/H', unit: '–', def: '0.95' },
          { key: 'criteria.omega_fraction', label: 'Hub rate above', sym: '|ω<sub>h</sub>|/ω<sub>max</sub>', unit: '–', def: '0.05' },
          { key: 'criteria.horizon', label: 'Judged until', sym: '/ t<sub>1</sub>', unit: '–', def: '2' },
          { key: 'tolerance', label: 'Bisection tolerance', unit: '–', def: '1e-3' },
        ],
      },
      {
        title: 'Fig. 14 flywheel',
        fields: [{ key: 'fw14.inertia', label: 'Flywheel inertia', sym: 'J<sub>f</sub>', unit: 'kg m²', def: '6.26' }],
      },
      {
        title: 'Mission requirements',
        fields: [
          { key: 'requirements.t_deployed_max', label: 'Deployed within', sym: 't<sub>1,max</sub>', unit: 's', def: '600' },
          { key: 'requirements.t_deployed_min', label: 'Not before', sym: 't<sub>1,min</sub>', unit: 's', def: '0' },
          { key: 'requirements.torque_limit', label: 'Torque limit', sym: 'M<sub>lim</sub>', unit: 'N m', def: '10', optional: true, placeholder: 'none' },
          { key: 'requirements.power_limit', label: 'Motor power limit', sym: 'P<sub>lim</sub>', unit: 'W', def: '2e4', optional: true, placeholder: 'none' },
          { key: 'requirements.omega_web_final', label: 'Final web rate', sym: 'ω<sub>s1</sub>', unit: 'rad/s', def: '0.25*2*pi/60', help: '0.25 rpm' },
          { key: 'requirements.rank_by', label: 'Least', unit: '–', def: 'energy_hub', type: 'select', options: [['energy_hub', 'hub energy E_h'], ['energy_motor', 'motor energy']] },
        ],
      },
      {
        title: 'Mission flywheel (least thickness per design)',
        fields: [
          { key: 'mfw.material.density', label: 'Density', sym: 'ρ', unit: 'kg/m³', def: '4450' },
          { key: 'mfw.material.poisson_ratio', label: 'Poisson\'s ratio', sym: 'ν', unit: '–', def: '0.33' },
          { key: 'mfw.material.ultimate_strength', label: 'Ultimate strength', sym: 'σ', unit: 'Pa', def: '900e6' },
          { key: 'mfw.radius', label: 'Disc radius', sym: 'r<sub>f</sub>', unit: 'm', def: '0.4' },
          { key: 'mfw.safety_factor', label: 'Safety factor', sym: 'SF', unit: '–', def: '1.3' },
        ],
      },
    ],
  });
  const searchBtn = button('Search torque & power (Fig. 14)', () => search(), { primary: true, id: 's-run' });
  const missionBtn = button('Size the mission', () => mission(), { primary: true, id: 's-mission' });
  form.element.addEventListener('submit', (e) => { e.preventDefault(); search(); });
  form.element.append(buttons(searchBtn, missionBtn));
  const preset = el('select', { id: 's-preset' },
    el('option', { value: '', text: 'Custom inputs' }),
    ...Object.entries(PRESETS).map(([k, p]) => el('option', { value: k, text: p.name })));
  preset.addEventListener('change', () => {
    const p = PRESETS[preset.value];
    if (p) { form.reset(p.values); saveURL(); }
  });
  const syncPreset = () => { preset.value = matchPreset(form, PRESETS); };
  form.element.addEventListener('input', syncPreset);
  form.element.addEventListener('change', syncPreset);
  inputs.append(el('div', { class: 'preset' }, el('label', { for: 's-preset', text: 'Paper case' }), preset), form.element);

  const status = statusLine();
  const charts = CHARTS.map((c) => el('div', { id: `s-plot-${c.key}`, class: 'plot', role: 'img', 'aria-label': `${c.key} against omega_max` }));
  const cellsBox = el('div', { class: 'cells' });
  const missionBox = el('div', { class: 'mission', id: 's-mission-result' });
  const missionPlot = el('div', { id: 's-plot-mission', class: 'plot', role: 'img', 'aria-label': 'Candidates over omega_max and r_h by binding limit' });
  let lastSizing = null;
  let lastMission = null;
  const exp = (name, get, csv) => [
    button('Export JSON', () => get() && download(`spinweb-${name}.json`, JSON.stringify(get(), null, 1)), { id: `s-export-${name}-json`, title: 'Request and result' }),
    button('Export CSV', () => get() && download(`spinweb-${name}.csv`, recordsCSV(csv(get())), 'text/csv'), { id: `s-export-${name}-csv`, title: name === 'sizing' ? 'One row per cell' : 'One row per candidate' }),
  ];
  const sizingBtns = exp('sizing', () => lastSizing, (d) => d.cells);
  const missionBtns = exp('mission', () => lastMission, (d) => d.candidates.map((c) => ({ ...c, violations: undefined, violation_text: violationText(c) })));
  setEnabled(sizingBtns, false, 'Nothing to export yet: press "Search torque & power" first.');
  setEnabled(missionBtns, false, 'Nothing to export yet: press "Size the mission" first.');
  const legend = el('ul', { class: 'runs legend', id: 's-legend', 'aria-label': 'Hub radius of each line' });
  const stale = staleMarker(results);
  results.append(
    status.node,
    el('h3', { text: 'Torque and power for arm deployment (Fig. 14)' }),
    legend,
    el('div', { class: 'plot-grid' }, ...charts.map((d, i) => figure(CHARTS[i].title, d))),
    cellsBox,
    buttons(...sizingBtns),
    el('h3', { text: 'Mission sizing' }),
    missionBox,
    buttons(...missionBtns),
  );
  missionBox.append(el('p', { class: 'note', text: 'Set the requirements and press "Size the mission".' }));
  status.node.textContent = 'Press "Search torque & power" for the Fig. 14 charts (the default grid of 35 cells takes a few seconds).';

  function common(body) {
    const ws = (body.hub_radius || []).filter((v) => typeof v === 'number' && v > 0);
    const system = { ...body.system, hub_radius: ws.length ? Math.min(...ws) : 1 };
    return { system, omega_max: body.omega_max, hub_radius: body.hub_radius, criteria: body.criteria, tolerance: body.tolerance };
  }

  function fail(err, map) {
    if (err.status === 422) {
      form.keyMap = { 'system.hub_radius': 'hub_radius', ...map };
      form.showServerErrors(err.fieldErrors);
      status.error('The server rejected some inputs: see the messages at the fields.');
    } else status.error(err.message);
    if (lastSizing || lastMission) stale.set('Out of date: the results below are of earlier inputs; the latest inputs were rejected.');
  }

  async function search() {
    const body = form.body();
    form.clearErrors();
    status.busy('Searching the least torque of every cell…');
    searchBtn.disabled = true;
    const t0 = performance.now();
    try {
      const req = { ...common(body), flywheel: body.fw14 };
      let res;
      try {
        res = await post('/sizing/torque-power', req);
      } catch (err) {
        // a grid too large for a synchronous answer runs as a job of kind 'sizing'
        if (err.status !== 422 || !err.fieldErrors.some((d) => d.type === 'too_many_cells')) throw err;
        res = await asJob(req);
      }
      lastSizing = { request: req, ...res };
      stale.clear();
      setEnabled(sizingBtns, true);
      status.ok(`${res.cells.length} cells in ${((performance.now() - t0) / 1000).toFixed(1)} s.`);
      renderSizing(res);
    } catch (err) {
      fail(err, { 'flywheel.inertia': 'fw14.inertia', flywheel: 'fw14.inertia' });
    } finally {
      searchBtn.disabled = false;
    }
  }

  async function asJob(req) {
    const job = await post('/jobs', { kind: 'sizing', params: req });
    for (;;) {
      await new Promise((r) => { setTimeout(r, 500); });
      const j = await get(`/jobs/${encodeURIComponent(job.id)}`);
      if (j.status === 'succeeded') return get(`/jobs/${encodeURIComponent(job.id)}/result`);
      if (j.status === 'failed' || j.status === 'cancelled') {
        throw new ApiError(0, null, `The sizing job ${job.id} ${j.status}${j.error ? `: ${j.error}` : ''}.`);
      }
      status.busy(`Large grid: job ${job.id} ${j.status}, ${(100 * (Number(j.progress) || 0)).toFixed(0)} % of the cells…`);
    }
  }

  async function mission() {
    const body = form.body();
    form.clearErrors();
    status.busy('Sizing the mission…');
    missionBtn.disabled = true;
    const t0 = performance.now();
    try {
      const req = { ...common(body), requirements: body.requirements, flywheel: body.mfw };
      const res = await post('/sizing/mission', req);
      lastMission = { request: req, ...res };
      stale.clear();
      setEnabled(missionBtns, true);
      status.ok(`${res.candidates.length} candidates, ${res.feasible_count} feasible, in ${((performance.now() - t0) / 1000).toFixed(1)} s.`);
      renderMission(res);
    } catch (err) {
      const map = {};
      for (const k of ['material.density', 'material.poisson_ratio', 'material.ultimate_strength', 'radius', 'safety_factor']) map[`flywheel.${k}`] = `mfw.${k}`;
      fail(err, map);
    } finally {
      missionBtn.disabled = false;
    }
  }

  function byRadius(cells) {
    const radii = [...new Set(cells.map((c) => c.hub_radius))].sort((a, b) => a - b);
    return radii.map((r, i) => ({ r, color: COLORS[i % COLORS.length], cells: cells.filter((c) => c.hub_radius === r).sort((a, b) => a.omega_max - b.omega_max) }));
  }

  function renderSizing(res) {
    const groups = byRadius(res.cells);
    // one legend for the four charts, above them (not over their frames)
    legend.replaceChildren(...groups.map((g) => {
      const li = el('li', {}, el('span', { class: 'swatch', style: `background:${g.color}` }));
      const name = el('span');
      name.innerHTML = `r<sub>h</sub> = ${fmt(g.r)} m`;
      li.append(name);
      return li;
    }));
    CHARTS.forEach((c, i) => {
      loglog(charts[i], groups.map((g) => {
        const ok = g.cells.filter((cell) => cell[c.key] != null && cell[c.key] > 0);
        return {
          name: `r<sub>h</sub> = ${fmt(g.r)} m`, color: g.color, x: ok.map((cell) => cell.omega_max), y: ok.map((cell) => cell[c.key]),
          hovertemplate: `ω_max %{x:.4g} rad/s<br>${c.key} %{y:.4g}<extra>r_h ${fmt(g.r)} m</extra>`,
        };
      }), { xTitle: 'ω<sub>max</sub> [rad/s]', yTitle: c.y, height: 300 });
    });
    const notFound = res.cells.filter((c) => !c.found);
    setChildren(cellsBox,
      notFound.length ? el('p', { class: 'warn', text: `${notFound.length} cell(s) with no successful torque: ${notFound.map((c) => `(${fmt(c.omega_max)} rad/s, ${fmt(c.hub_radius)} m)`).join(', ')}` }) : null,
      res.warnings?.length ? warningsList(res.warnings) : null,
      el('details', {}, el('summary', { text: `All ${res.cells.length} cells (table)` }),
        dataTable(CELL_COLUMNS, res.cells, { rowClass: (c) => (c.found ? '' : 'bad') })),
    );
  }

  function violationText(c) {
    return (c.violations || []).map((v) => `${LIMIT_TEXT[v.limit] || v.limit}: ${fmt(v.value)} vs ${fmt(v.bound)}${v.ratio != null ? ` (×${fmt(v.ratio, 3)})` : ''}`).join('; ');
  }

  function renderMission(res) {
    const rec = res.recommended;
    const card = rec
      ? el('div', { class: 'verdict feasible', id: 's-recommended' },
        el('strong', { text: 'Recommended design' }),
        el('span', { text: ` (least ${res.rank_by === 'energy_motor' ? 'motor energy' : 'hub energy'} of ${res.feasible_count} feasible of ${res.candidates.length})` }),
        el('dl', { class: 'design' },
          ...[
            ['ω<sub>max</sub> = ω<sub>0</sub>', rec.omega_max, 'rad/s'], ['r<sub>h</sub>', rec.hub_radius, 'm'],
            ['M<sub>max</sub>', rec.torque_max, 'N m'], ['t<sub>1</sub>', rec.t_deployed, 's'],
            ['P<sub>motor,max</sub>', rec.power_motor_peak, 'W'], ['E<sub>h</sub>', rec.energy_hub, 'J'],
            ['flywheel t<sub>min</sub>', mm(rec.flywheel_thickness_min), 'mm'], ['flywheel mass', rec.flywheel_mass, 'kg'],
          ].map(([k, v, u]) => { const dt = el('dt'); dt.innerHTML = k; return el('div', {}, dt, el('dd', { text: `${fmt(v)} ${u}` })); })))
      : el('div', { class: 'verdict infeasible', id: 's-recommended' },
        el('strong', { text: 'No design meets every limit.' }),
        el('span', { text: ` Binding limits: ${summarizeBinding(res.candidates)}.` }));
    setChildren(missionBox, card,
      res.warnings?.length ? warningsList(res.warnings) : null,
      figure('Candidates over (ω<sub>max</sub>, r<sub>h</sub>) by binding limit', missionPlot),
      el('details', {}, el('summary', { text: `All ${res.candidates.length} candidates and their binding limits (table)` }),
        dataTable([
          ...CELL_COLUMNS.slice(0, 4),
          { key: 'power_motor_peak', label: 'P<sub>motor,max</sub>', unit: 'W' },
          { key: 'energy_hub', label: 'E<sub>h</sub>', unit: 'J' },
          { key: 'flywheel_thickness_min', label: 'flywheel t<sub>min</sub>', unit: 'mm', value: (c) => mm(c.flywheel_thickness_min) },
          { key: 'feasible', label: 'feasible', value: (c) => (c.feasible ? 'yes' : 'no') },
          { key: 'binding_limit', label: 'binding limit', value: (c) => (c.binding_limit ? LIMIT_TEXT[c.binding_limit] || c.binding_limit : '—') },
          { key: 'violations', label: 'violations (value vs limit)', value: (c) => violationText(c) || '—' },
        ], res.candidates, { rowClass: (c) => (c === rec || (rec && c.omega_max === rec.omega_max && c.hub_radius === rec.hub_radius) ? 'recommended' : c.feasible ? 'good' : 'bad') })));
    const cats = ['feasible', ...Object.keys(LIMIT_TEXT)];
    const ws = [...new Set(res.candidates.map((c) => c.omega_max))].sort((x, y) => x - y);
    const rs = [...new Set(res.candidates.map((c) => c.hub_radius))].sort((x, y) => x - y);
    const traces = cats.map((cat) => {
      const cs = res.candidates.filter((c) => (c.feasible ? 'feasible' : c.binding_limit || 'no_solution') === cat);
      return {
        type: 'scatter', mode: 'markers', name: cat === 'feasible' ? 'feasible' : `binding: ${LIMIT_TEXT[cat]}`,
        x: cs.map((c) => c.omega_max), y: cs.map((c) => c.hub_radius), text: cs.map((c) => violationText(c) || 'meets every limit'),
        marker: { size: 14, color: LIMIT_COLORS[cat], symbol: cat === 'feasible' ? 'circle' : 'square', line: { color: '#333', width: 0.5 } },
        hovertemplate: 'ω_max %{x:.4g} rad/s, r_h %{y:.4g} m<br>%{text}<extra></extra>',
      };
    }).filter((t) => t.x.length);
    if (rec) {
      traces.push({ type: 'scatter', mode: 'markers', name: 'recommended', x: [rec.omega_max], y: [rec.hub_radius], marker: { size: 24, symbol: 'star-open', color: '#000', line: { width: 2 } }, hoverinfo: 'skip' });
    }
    react(missionPlot, traces, baseLayout({
      height: 340, hovermode: 'closest',
      margin: { l: 64, r: 12, t: 10, b: 96 },
      legend: { orientation: 'h', x: 0, y: -0.3, yanchor: 'top', font: { size: 11 } },
      xaxis: axis({ type: 'log', title: { text: 'ω<sub>max</sub> [rad/s]' }, tickmode: 'array', tickvals: ws, ticktext: ws.map((v) => fmt(v)) }),
      yaxis: axis({ type: 'log', title: { text: 'r<sub>h</sub> [m]' }, tickmode: 'array', tickvals: rs, ticktext: rs.map((v) => fmt(v)) }),
    }), CONFIG);
  }

  function summarizeBinding(cands) {
    const count = {};
    for (const c of cands) if (c.binding_limit) count[c.binding_limit] = (count[c.binding_limit] || 0) + 1;
    return Object.entries(count).map(([k, n]) => `${LIMIT_TEXT[k] || k} (${n})`).join(', ') || 'none';
  }

  form.loadURL(params);
  syncPreset();
  return {
    form,
    urlEntries: () => form.urlEntries(),
    onShow() {
      for (const p of [...charts, missionPlot]) if (p.data) Plotly.Plots.resize(p);
    },
  };
}
