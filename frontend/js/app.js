// spinweb page: tabs, URL state (shareable, reload restores), health, the panels.
import { get, setApiKey, apiKey } from './api.js';
import { debounce } from './util.js';
import * as analytical from './analytical.js';
import * as budgets from './budgets.js';
import * as sizing from './sizing.js';
import * as fe from './fe.js';
import * as optimal from './optimal.js';
import * as dispersion from './dispersion.js';

const PANELS = { analytical, budgets, sizing, optimal, fe, dispersion };
const panels = {};
let current = null;

function writeURL() {
  const params = new URLSearchParams();
  params.set('tab', current);
  for (const p of Object.values(panels)) for (const [k, v] of p.urlEntries()) params.set(k, v);
  const url = `${location.pathname}?${params.toString()}`;
  if (url !== location.pathname + location.search) history.replaceState(null, '', url);
}
const saveURL = debounce(writeURL, 150);

function show(name, { focus = false } = {}) {
  if (!PANELS[name]) name = 'analytical';
  current = name;
  for (const tab of document.querySelectorAll('[role=tab]')) {
    const on = tab.dataset.tab === name;
    tab.setAttribute('aria-selected', String(on));
    tab.tabIndex = on ? 0 : -1;
    if (on && focus) tab.focus();
  }
  for (const [n, p] of Object.entries(panels)) {
    p.section.hidden = n !== name;
  }
  panels[name].onShow();
  writeURL();
}

/** Fill panel `name`'s form with `values` ({field key: raw text}) and show it. */
function sendTo(name, values) {
  if (!panels[name]?.receive) return;
  panels[name].receive(values);
  show(name);
}

function tabs() {
  const list = [...document.querySelectorAll('[role=tab]')];
  for (const tab of list) {
    tab.addEventListener('click', () => show(tab.dataset.tab));
    tab.addEventListener('keydown', (e) => {
      const i = list.indexOf(tab);
      let j = null;
      if (e.key === 'ArrowRight') j = (i + 1) % list.length;
      else if (e.key === 'ArrowLeft') j = (i - 1 + list.length) % list.length;
      else if (e.key === 'Home') j = 0;
      else if (e.key === 'End') j = list.length - 1;
      if (j !== null) { e.preventDefault(); show(list[j].dataset.tab, { focus: true }); }
    });
  }
}

async function health() {
  const box = document.getElementById('health');
  try {
    const h = await get('/health');
    box.textContent = `API ${h.status} · v${h.version}`;
    box.className = 'health ok';
  } catch (err) {
    box.textContent = 'API unreachable';
    box.className = 'health bad';
    box.title = err.message;
  }
}

function tools() {
  const btn = document.getElementById('copy-link');
  btn.addEventListener('click', async () => {
    writeURL();
    try {
      await navigator.clipboard.writeText(location.href);
      btn.textContent = 'Link copied';
    } catch {
      btn.textContent = 'Link in the address bar';
    }
    setTimeout(() => { btn.textContent = 'Copy link'; }, 1800);
  });
  const key = document.getElementById('api-key');
  key.value = apiKey();
  key.addEventListener('change', () => setApiKey(key.value.trim()));
}

function start() {
  if (!window.Plotly) {
    document.getElementById('main').textContent = 'Plotly.js did not load (/vendor/plotly.min.js): install the "plotly" Python package on the server.';
    return;
  }
  const params = new URLSearchParams(location.search);
  for (const [name, mod] of Object.entries(PANELS)) {
    const section = document.getElementById(`panel-${name}`);
    panels[name] = mod.create(section, { saveURL, params, sendTo });
    panels[name].section = section;
  }
  tabs();
  tools();
  health();
  show(params.get('tab') || 'analytical');
}

if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', start);
else start();
