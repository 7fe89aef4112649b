// Small helpers: DOM building, number parsing and formatting, downloads.

/** Create an element: el('div', {class: 'x', onclick: f}, child, 'text', ...). */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === null || v === undefined || v === false) continue;
    if (k === 'class') node.className = v;
    else if (k === 'text') node.textContent = v;
    else if (k === 'dataset') Object.assign(node.dataset, v);
    else if (k.startsWith('on') && typeof v === 'function') node.addEventListener(k.slice(2), v);
    else if (v === true) node.setAttribute(k, '');
    else node.setAttribute(k, String(v));
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

/**
 * Parse a number typed by a person: plain numbers and small arithmetic with pi,
 * e.g. "pi/10", "0.25*2*pi/60", "1.8e11", "2^10". Returns NaN when it is not one.
 */
export function parseNumber(text) {
  const s = String(text).trim().toLowerCase().replace(/π/g, 'pi').replace(/×/g, '*');
  if (s === '') return NaN;
  if (/^[+-]?(\d+\.?\d*|\.\d+)(e[+-]?\d+)?$/.test(s)) return Number(s);
  let i = 0;
  const peek = () => s[i];
  const skip = () => { while (s[i] === ' ') i += 1; };
  const fail = () => { throw new Error('bad'); };
  function atom() {
    skip();
    if (peek() === '(') { i += 1; const v = expr(); skip(); if (peek() !== ')') fail(); i += 1; return v; }
    if (s.startsWith('pi', i)) { i += 2; return Math.PI; }
    const m = /^(\d+\.?\d*|\.\d+)(e[+-]?\d+)?/.exec(s.slice(i));
    if (!m) fail();
    i += m[0].length;
    return Number(m[0]);
  }
  function unary() {
    skip();
    if (peek() === '-') { i += 1; return -unary(); }
    if (peek() === '+') { i += 1; return unary(); }
    const base = atom();
    skip();
    if (peek() === '^' || s.startsWith('**', i)) { i += peek() === '^' ? 1 : 2; return base ** unary(); }
    return base;
  }
  function term() {
    let v = unary();
    for (;;) {
      skip();
      if (peek() === '*' && s[i + 1] !== '*') { i += 1; v *= unary(); } else if (peek() === '/') { i += 1; v /= unary(); } else return v;
    }
  }
  function expr() {
    let v = term();
    for (;;) {
      skip();
      if (peek() === '+') { i += 1; v += term(); } else if (peek() === '-') { i += 1; v -= term(); } else return v;
    }
  }
  try {
    const v = expr();
    skip();
    return i === s.length && Number.isFinite(v) ? v : NaN;
  } catch {
    return NaN;
  }
}

/** A list of numbers separated by commas, semicolons or spaces; null when one is bad. */
export function parseList(text) {
  const parts = String(text).split(/[,;\s]+/).filter((p) => p !== '');
  const values = parts.map(parseNumber);
  return values.some((v) => Number.isNaN(v)) ? null : values;
}

/** A number for people: 4 significant digits, exponent form when very large or small. */
export function fmt(v, digits = 4) {
  if (v === null || v === undefined) return '—';
  if (typeof v === 'boolean') return v ? 'yes' : 'no';
  if (typeof v !== 'number') return String(v);
  if (!Number.isFinite(v)) return String(v);
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e6 || a < 1e-3) return v.toExponential(digits - 1).replace('e+', 'e');
  return String(Number(v.toPrecision(digits)));
}

/** Replace a node's children, skipping null/undefined/false. */
export function setChildren(node, ...children) {
  node.replaceChildren(...children.flat().filter((c) => c !== null && c !== undefined && c !== false));
  return node;
}

/** A captioned figure around a plot div. */
export function figure(caption, plotDiv) {
  const cap = el('figcaption');
  cap.innerHTML = caption;
  return el('figure', { class: 'fig' }, cap, plotDiv);
}

/** Offer text as a file download. */
export function download(name, text, type = 'application/json') {
  const blob = new Blob([text], { type });
  const url = URL.createObjectURL(blob);
  const a = el('a', { href: url, download: name });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}

/** CSV of the equal-length array fields of a result (the time series). */
export function seriesCSV(result) {
  const names = Object.keys(result).filter((k) => Array.isArray(result[k]) && result[k].length
    && result[k].every((v) => v === null || typeof v === 'number'));
  if (!names.length) return '';
  const n = Math.max(...names.map((k) => result[k].length));
  const cols = names.filter((k) => result[k].length === n);
  const rows = [cols.join(',')];
  for (let i = 0; i < n; i += 1) rows.push(cols.map((k) => (result[k][i] ?? '')).join(','));
  return `${rows.join('\n')}\n`;
}

/** CSV of a list of flat records (nested values left out). */
export function recordsCSV(records) {
  if (!records.length) return '';
  const keys = Object.keys(records[0]).filter((k) => typeof records[0][k] !== 'object' || records[0][k] === null);
  const cell = (v) => {
    if (v === null || v === undefined) return '';
    const s = String(v);
    return /[",\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
  };
  return `${[keys.join(','), ...records.map((r) => keys.map((k) => cell(r[k])).join(','))].join('\n')}\n`;
}

/** Seconds as "1 h 2 min", "3 min 4 s", "5.6 s". */
export function duration(s) {
  if (!Number.isFinite(s) || s < 0) return '—';
  if (s < 10) return `${s.toFixed(1)} s`;
  if (s < 60) return `${Math.round(s)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
  return `${Math.floor(s / 3600)} h ${Math.round((s % 3600) / 60)} min`;
}

export function debounce(fn, ms) {
  let t = null;
  return (...args) => { clearTimeout(t); t = setTimeout(() => fn(...args), ms); };
}

/**
 * Time left of a job from its progress reports. The clock starts at the first report that
 * shows progress (p > 0): the time before it holds one-off costs (compiling or loading the
 * numba kernels, building the model) that the rest of the run does not repeat, so it is not
 * counted as work. `observe(p, t)` with t in seconds; `left(p, t)` is NaN until the progress
 * has moved by `minStep` since that first report.
 */
export class TimeLeft {
  constructor(minStep = 0.005) {
    this.minStep = minStep;
    this.ref = null;
  }

  observe(p, t) {
    if (this.ref === null && p > 0) this.ref = { t, p };
  }

  left(p, t) {
    if (this.ref === null) return NaN;
    const dp = p - this.ref.p;
    if (!(dp >= this.minStep) || p >= 1) return NaN;
    return ((t - this.ref.t) * (1 - p)) / dp;
  }
}
