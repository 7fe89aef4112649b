// Declarative forms: fields with symbol and unit, conditional visibility, the request body,
// the server's 422 messages shown at their field, and URL round-trips of the raw inputs.
import { el, parseNumber } from './util.js';

const LAW_TAGS = new Set(['none', 'droop', 'spin_up', 'scheduled']);

function setPath(obj, path, value) {
  const parts = path.split('.');
  let o = obj;
  for (const p of parts.slice(0, -1)) {
    if (typeof o[p] !== 'object' || o[p] === null) o[p] = {};
    o = o[p];
  }
  o[parts[parts.length - 1]] = value;
}

/**
 * A form of field groups.
 * field: {key, label, sym (trusted HTML), unit, def (raw text), type: number|int|list|select|checkbox,
 *         options [[value, text]], placeholder, help, when(raw) -> bool, send (default true),
 *         optional (empty -> null), omitEmpty (empty -> left out)}
 */
export class Form {
  constructor({ prefix, groups, onInput, keyMap = {} }) {
    this.prefix = prefix;
    this.groups = groups;
    this.fields = groups.flatMap((g) => g.fields);
    this.byKey = new Map(this.fields.map((f) => [f.key, f]));
    this.keyMap = keyMap; // server path -> field key, for fields sent under another name
    this.onInput = onInput || (() => {});
    this.inputs = new Map();
    this.rows = new Map();
    this.errors = new Map();
    this.element = el('form', { class: 'inputs-form', novalidate: true, autocomplete: 'off' });
    this.formError = el('div', { class: 'form-error', role: 'alert', hidden: true });
    this.groupEls = [];
    for (const g of groups) {
      const fs = el('fieldset', { class: 'group' }, el('legend', { text: g.title }));
      for (const f of g.fields) fs.append(this.#row(f));
      this.groupEls.push([g, fs]);
      this.element.append(fs);
    }
    this.element.append(this.formError);
    // an edited field's error is about the value it had: clear it (and the form's messages)
    const edited = (e) => {
      const key = e.target?.name;
      if (key && this.errors.has(key)) this.clearFieldError(key);
      this.clearFormMessages();
    };
    this.element.addEventListener('input', (e) => { edited(e); this.refresh(); this.onInput(); });
    this.element.addEventListener('change', (e) => { edited(e); this.refresh(); this.onInput(); });
    this.refresh();
  }

  /** New defaults {key: raw}: fields still at their old default take the new one. */
  setDefaults(values) {
    for (const [key, v] of Object.entries(values)) {
      const f = this.byKey.get(key);
      if (!f) continue;
      const text = v === null || v === undefined ? '' : String(v);
      const atDefault = this.get(key) === (f.def ?? '');
      f.def = text;
      if (atDefault) this.set(key, text);
    }
    this.refresh();
  }

  /** "m_h" from a field's symbol HTML (or its label when it has none). */
  static plainSym(f) {
    if (!f.sym) return f.label.replace(/<[^>]+>/g, '');
    return f.sym.replace(/<sub>(.*?)<\/sub>/g, '_$1').replace(/<[^>]+>/g, '');
  }

  /**
   * The visible fields that differ from their defaults, as short "symbol value unit" texts
   * (run labels); `skip(key)` leaves fields out.
   */
  changes(skip = () => false) {
    const raw = this.raw();
    const out = [];
    for (const f of this.fields) {
      if (skip(f.key) || !this.visible(f.key, raw)) continue;
      const g = this.groups.find((gr) => gr.fields.includes(f));
      if (g.when && !g.when(raw)) continue;
      const v = raw[f.key].trim();
      if (v === (f.def ?? '').trim()) continue;
      if (f.type === 'checkbox') out.push(`${f.label.toLowerCase()}${v === 'true' ? '' : ' off'}`);
      else if (f.type === 'select') out.push(`${f.label.toLowerCase()} ${v}`);
      else if (v === '') out.push(`${Form.plainSym(f)} default`);
      else out.push(`${Form.plainSym(f)} ${v}${f.unit && f.unit !== '–' ? ` ${f.unit}` : ''}`);
    }
    return out;
  }

  id(key) {
    return `${this.prefix}-${key.replace(/[^a-zA-Z0-9_]/g, '-')}`;
  }

  #row(f) {
    const id = this.id(f.key);
    const label = el('label', { for: id });
    label.innerHTML = f.sym ? `${f.label} <span class="sym">${f.sym}</span>` : f.label;
    let input;
    if (f.type === 'select') {
      input = el('select', { id, name: f.key });
      for (const [v, t] of f.options) input.append(el('option', { value: v, text: t }));
      input.value = f.def;
    } else if (f.type === 'checkbox') {
      input = el('input', { id, name: f.key, type: 'checkbox' });
      input.checked = f.def === 'true';
    } else {
      input = el('input', {
        id,
        name: f.key,
        type: 'text',
        inputmode: f.type === 'list' ? 'text' : 'decimal',
        spellcheck: 'false',
        placeholder: f.placeholder || '',
      });
      input.value = f.def ?? '';
    }
    const errId = `${id}-err`;
    const helpId = `${id}-help`;
    input.setAttribute('aria-describedby', f.help ? `${errId} ${helpId}` : errId);
    const unit = el('span', { class: 'unit', title: 'unit', text: f.unit ? `[${f.unit}]` : '[–]' });
    const err = el('div', { class: 'field-error', id: errId, role: 'alert' });
    const row = el('div', { class: `field field-${f.type || 'number'}`, dataset: { key: f.key } }, label, input, unit, err);
    if (f.help || f.helpFn) row.append(el('div', { class: 'help', id: helpId, text: f.help || '' }));
    if (f.helpFn) input.setAttribute('aria-describedby', `${errId} ${helpId}`);
    this.inputs.set(f.key, input);
    this.rows.set(f.key, row);
    this.errors.set(f.key, err);
    return row;
  }

  /** Raw text of every field (checkboxes 'true'/'false'). */
  raw() {
    const out = {};
    for (const f of this.fields) {
      const input = this.inputs.get(f.key);
      out[f.key] = f.type === 'checkbox' ? String(input.checked) : input.value;
    }
    return out;
  }

  get(key) {
    return this.raw()[key];
  }

  set(key, value) {
    const f = this.byKey.get(key);
    const input = this.inputs.get(key);
    if (!f || !input) return;
    if (f.type === 'checkbox') input.checked = String(value) === 'true';
    else input.value = value ?? '';
  }

  /** Defaults, then `values` on top; no input event. */
  reset(values = {}) {
    for (const f of this.fields) this.set(f.key, f.def ?? '');
    for (const [k, v] of Object.entries(values)) this.set(k, v);
    this.clearErrors();
    this.refresh();
  }

  visible(key, raw = this.raw()) {
    const f = this.byKey.get(key);
    return !f.when || f.when(raw);
  }

  refresh() {
    const raw = this.raw();
    for (const f of this.fields) this.rows.get(f.key).hidden = !this.visible(f.key, raw);
    for (const f of this.fields) if (f.placeholderFn) this.inputs.get(f.key).placeholder = f.placeholderFn(raw);
    for (const f of this.fields) if (f.helpFn) this.rows.get(f.key).querySelector('.help').textContent = f.helpFn(raw);
    for (const [g, fs] of this.groupEls) fs.hidden = g.when ? !g.when(raw) : false;
  }

  /** The request body of the visible fields. Unparseable text is sent as is: the server names it. */
  body() {
    const raw = this.raw();
    const out = {};
    for (const f of this.fields) {
      if (f.send === false || !this.visible(f.key, raw)) continue;
      const g = this.groups.find((gr) => gr.fields.includes(f));
      if (g.when && !g.when(raw)) continue;
      const text = raw[f.key].trim();
      let value;
      if (f.type === 'checkbox') value = text === 'true';
      else if (f.type === 'select') value = text;
      else if (text === '') {
        if (f.omitEmpty || !f.optional) continue; // required: the server says so
        value = null;
      } else if (f.type === 'list') {
        value = text.split(/[,;\s]+/).filter((p) => p !== '').map((p) => {
          const v = parseNumber(p);
          return Number.isNaN(v) ? p : v;
        });
      } else {
        const v = parseNumber(text);
        value = Number.isNaN(v) ? text : v;
      }
      setPath(out, f.transmitAs || f.key, value);
    }
    return out;
  }

  clearFieldError(key) {
    const err = this.errors.get(key);
    if (!err) return;
    err.textContent = '';
    this.inputs.get(key).removeAttribute('aria-invalid');
    this.rows.get(key).classList.remove('invalid');
  }

  clearFormMessages() {
    this.formError.hidden = true;
    this.formError.textContent = '';
  }

  /** True while a field or the form shows an error. */
  hasErrors() {
    return !this.formError.hidden || [...this.errors.values()].some((e) => e.textContent);
  }

  clearErrors() {
    for (const key of this.errors.keys()) this.clearFieldError(key);
    this.clearFormMessages();
  }

  /** Show a message at a field (or at the form when there is no such field). */
  fieldError(key, msg) {
    const err = this.errors.get(key);
    if (!err || !this.visible(key)) {
      this.formMessage(`${key}: ${msg}`);
      return;
    }
    err.textContent = err.textContent ? `${err.textContent}; ${msg}` : msg;
    this.inputs.get(key).setAttribute('aria-invalid', 'true');
    this.rows.get(key).classList.add('invalid');
  }

  formMessage(msg) {
    this.formError.hidden = false;
    this.formError.append(el('div', { text: msg }));
  }

  /** Map a 422 loc to a field key: [body, (params), path..., (index)]. */
  keyFor(loc) {
    let parts = (loc || []).map(String);
    if (parts[0] === 'body') parts = parts.slice(1);
    if (parts[0] === 'params') parts = parts.slice(1);
    parts = parts.filter((p, i) => !(i > 0 && LAW_TAGS.has(p) && parts[i - 1] === 'control'));
    let index = null;
    const named = [];
    for (const p of parts) {
      if (/^\d+$/.test(p)) index = Number(p); else named.push(p);
    }
    for (let n = named.length; n > 0; n -= 1) {
      const path = named.slice(0, n).join('.');
      const key = this.keyMap[path] || path;
      const f = this.byKey.get(key);
      if (f) return { key, index, rest: named.slice(n).join('.') };
    }
    return { key: null, index, rest: parts.join('.') };
  }

  /** Show the server's 422 detail at the fields; returns how many were placed. */
  showServerErrors(detail) {
    this.clearErrors();
    let placed = 0;
    let first = null;
    for (const d of detail || []) {
      const { key, index, rest } = this.keyFor(d.loc);
      let msg = d.msg || 'invalid';
      if (index !== null) msg = `value ${index + 1}: ${msg}`;
      if (rest) msg = `${rest}: ${msg}`;
      if (key && this.visible(key)) {
        this.fieldError(key, msg);
        placed += 1;
        first = first || this.inputs.get(key);
      } else {
        const where = (d.loc || []).filter((p) => p !== 'body').join('.');
        this.formMessage(where ? `${where}: ${d.msg}` : d.msg);
      }
    }
    if (first) first.focus({ preventScroll: false });
    return placed;
  }

  /** [name, raw] of the fields that differ from their defaults, for the URL. */
  urlEntries() {
    const raw = this.raw();
    return this.fields.filter((f) => raw[f.key] !== (f.def ?? '')).map((f) => [`${this.prefix}.${f.key}`, raw[f.key]]);
  }

  /** Restore from URL parameters written by urlEntries(); true if any applied. */
  loadURL(params) {
    const values = {};
    let any = false;
    for (const f of this.fields) {
      const name = `${this.prefix}.${f.key}`;
      if (params.has(name)) { values[f.key] = params.get(name); any = true; }
    }
    if (any) this.reset(values);
    return any;
  }
}

// Field sets shared by the panels --------------------------------------------------------

export const PI10 = 'pi/10';

export function systemFields(d = {}, { hideRadius = false } = {}) {
  const v = (k, x) => (k in d ? d[k] : x);
  return [
    { key: 'system.hub_mass', label: 'Hub mass', sym: 'm<sub>h</sub>', unit: 'kg', def: v('hub_mass', '100') },
    { key: 'system.hub_radius', label: 'Hub radius', sym: 'r<sub>h</sub>', unit: 'm', def: v('hub_radius', '6.3'), when: hideRadius ? () => false : undefined },
    { key: 'system.hub_inertia', label: 'Hub inertia', sym: 'J<sub>h</sub>', unit: 'kg m²', def: '', optional: true, placeholder: 'm_h r_h²/2' },
    { key: 'system.web_side', label: 'Web side', sym: 'S', unit: 'm', def: v('web_side', '100') },
    { key: 'system.web_mass', label: 'Web mass', sym: 'm<sub>w</sub>', unit: 'kg', def: v('web_mass', '122') },
    { key: 'system.corner_mass', label: 'Corner mass', sym: 'm<sub>c</sub>', unit: 'kg', def: v('corner_mass', '1') },
    { key: 'system.arms', label: 'Arms', sym: 'n', unit: '–', def: '4', type: 'int' },
    { key: 'system.arm_length', label: 'Arm length', sym: 'H', unit: 'm', def: '', optional: true, placeholder: 'S/2' },
    {
      key: 'system.arm_model', label: 'Arm model', unit: '–', def: 'lagrange', type: 'select',
      options: [['lagrange', 'lagrange'], ['paper', 'paper']],
      help: 'lagrange: conserves momentum (default); paper: Eqs. 18-28 as printed, for the paper\'s figures',
    },
    {
      key: 'system.coiled_mass_on_hub', label: 'Coiled mass on hub', unit: '–', def: 'false', type: 'checkbox',
      when: (r) => r['system.arm_model'] === 'paper',
    },
  ];
}

export const LAWS = [
  ['droop', 'droop (Eq. 7)'],
  ['none', 'none (M = 0)'],
  ['spin_up', 'spin-up ramp'],
  ['scheduled', 'scheduled'],
];

export function controlFields(d = {}) {
  const law = (...laws) => (r) => laws.includes(r['control.law']);
  return [
    { key: 'control.law', label: 'Control law', unit: '–', def: d.law || 'droop', type: 'select', options: LAWS, helpFn: lawHelp },
    { key: 'control.torque_max', label: 'Stall torque', sym: 'M<sub>max</sub>', unit: 'N m', def: d.torque_max || '126', when: law('droop') },
    { key: 'control.omega_max', label: 'Max hub rate', sym: 'ω<sub>max</sub>', unit: 'rad/s', def: d.omega_max || PI10, when: law('droop', 'spin_up') },
    { key: 'control.off_time', label: 'Torque off at', sym: 't<sub>off</sub>', unit: 's', def: '', optional: true, placeholder: 'never', when: law('droop') },
    { key: 'control.ramp_time', label: 'Ramp time', sym: 'Δt', unit: 's', def: '75', when: law('spin_up') },
    { key: 'control.torque', label: 'Torque', sym: 'M', unit: 'N m', def: '126', when: law('scheduled') },
    { key: 'control.until_fraction', label: 'Until L =', sym: 'f H', unit: '–', def: '0.95', when: law('scheduled') },
  ];
}

const LAW_HELP = {
  droop: 'M = M_max (1 − ω_h/ω_max), 0 after t_off',
  none: 'free deployment: give ω_0',
  spin_up: 'ω_h linear from ω_0 to ω_max over Δt, then held',
  scheduled: 'constant M until L = f H, then 0',
};
function lawHelp(r) {
  return LAW_HELP[r['control.law']] || '';
}

/** The preset key whose values the form holds now, or ''. */
export function matchPreset(form, presets) {
  const now = JSON.stringify(form.urlEntries());
  for (const [k, p] of Object.entries(presets)) {
    const probe = new Form({ prefix: form.prefix, groups: form.groups });
    probe.reset(p.values);
    if (JSON.stringify(probe.urlEntries()) === now) return k;
  }
  return '';
}

export function omega0Placeholder(r) {
  return { droop: 'ω_max', spin_up: '0' }[r['control.law']] || 'required';
}

export function simulationFields(d = {}) {
  return [
    { key: 'simulation.t_end', label: 'Simulated time', sym: 't<sub>end</sub>', unit: 's', def: d.t_end || '300' },
    { key: 'simulation.omega_0', label: 'Initial hub rate', sym: 'ω<sub>0</sub>', unit: 'rad/s', def: '', optional: true, placeholderFn: omega0Placeholder },
    { key: 'simulation.initial_length', label: 'Initial length', sym: 'L<sub>0</sub>', unit: 'm', def: '', optional: true, placeholder: '0.01 H', when: d.noInitialLength ? () => false : undefined },
    { key: 'simulation.samples', label: 'Output samples', unit: '–', def: d.samples || '1001', type: 'int' },
  ];
}
