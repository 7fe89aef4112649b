// Panel scaffolding shared by the four panels.
import { el, fmt } from './util.js';

/** Two columns: inputs (form) and results. */
export function scaffold(section, { title, intro }) {
  const inputs = el('div', { class: 'panel-inputs' }, el('h2', { text: title }), intro ? el('p', { class: 'intro', text: intro }) : null);
  const results = el('div', { class: 'panel-results', 'aria-live': 'polite' });
  section.append(inputs, results);
  return { inputs, results };
}

/** A status line: busy / ok / error text. */
export function statusLine() {
  const node = el('div', { class: 'status', role: 'status' });
  return {
    node,
    busy(msg) { node.className = 'status busy'; node.textContent = msg; },
    ok(msg) { node.className = 'status ok'; node.textContent = msg; },
    error(msg) { node.className = 'status error'; node.textContent = msg; },
    clear() { node.className = 'status'; node.textContent = ''; },
  };
}

/** A table of key/value rows: [label (HTML), value, unit, {cls}]. */
export function kvTable(rows, caption) {
  const t = el('table', { class: 'kv' });
  if (caption) t.append(el('caption', { text: caption }));
  const tb = el('tbody');
  for (const [label, value, unit, opts = {}] of rows) {
    const th = el('th', { scope: 'row' });
    th.innerHTML = label;
    tb.append(el('tr', { class: opts.cls || '' }, th, el('td', { class: 'num', text: typeof value === 'string' ? value : fmt(value) }), el('td', { class: 'unit', text: unit ? `[${unit}]` : '' })));
  }
  t.append(tb);
  return t;
}

/** Plain text of a column's label and unit, for the narrow-screen cards (data-label). */
function plainLabel(c) {
  const d = document.createElement('div');
  d.innerHTML = c.label || '';
  for (const sub of d.querySelectorAll('sub')) sub.textContent = `_${sub.textContent}`;
  const text = d.textContent.trim();
  return c.unit ? `${text} [${c.unit}]` : text;
}

/**
 * A data table: columns [{key, label (HTML), unit, fmt}], rows of records. `cards`: below
 * 640 px each row becomes a card of "label: value" lines (no sideways scrolling).
 */
export function dataTable(columns, records, { caption, rowClass, cards = false } = {}) {
  const t = el('table', { class: cards ? 'data cards' : 'data' });
  if (caption) t.append(el('caption', { text: caption }));
  const head = el('tr');
  for (const c of columns) {
    const th = el('th', { scope: 'col' });
    th.innerHTML = c.unit ? `${c.label}<br><span class="unit">[${c.unit}]</span>` : c.label;
    head.append(th);
  }
  t.append(el('thead', {}, head));
  const tb = el('tbody');
  for (const r of records) {
    const tr = el('tr', { class: rowClass ? rowClass(r) : '' });
    for (const c of columns) {
      const v = c.value ? c.value(r) : r[c.key];
      const td = el('td', { class: typeof v === 'number' ? 'num' : '', 'data-label': cards ? plainLabel(c) : null });
      if (v instanceof Node) td.append(v); else td.textContent = c.fmt ? c.fmt(v, r) : fmt(v);
      tr.append(td);
    }
    tb.append(tr);
  }
  t.append(tb);
  return el('div', { class: 'table-wrap' }, t);
}

/** A row of buttons. */
export function buttons(...list) {
  return el('div', { class: 'buttons' }, ...list);
}

export function button(text, onclick, { primary = false, type = 'button', id, title, cls = '', disabled = false } = {}) {
  return el('button', { type, class: `${primary ? 'primary' : ''} ${cls}`.trim(), id, title, onclick, text, disabled, dataset: title ? { title } : null });
}

/** Enable or disable export buttons: disabled (with the reason as tooltip) until a result exists. */
export function setEnabled(btns, on, why = 'Nothing to export yet: run it first.') {
  for (const b of btns) {
    b.disabled = !on;
    if (on) b.removeAttribute('aria-disabled'); else b.setAttribute('aria-disabled', 'true');
    b.title = on ? (b.dataset.title || '') : why;
  }
}

/**
 * Results of earlier inputs: after a rejected run, mark the results box out of date (a note
 * at its top, the results dimmed) until the next run succeeds.
 */
export function staleMarker(results) {
  const note = el('div', { class: 'stale-note', role: 'status', hidden: true });
  results.prepend(note);
  return {
    node: note,
    set(text) {
      note.textContent = text;
      note.hidden = false;
      results.classList.add('stale');
    },
    clear() {
      note.hidden = true;
      note.textContent = '';
      results.classList.remove('stale');
    },
  };
}

export function warningsList(warnings) {
  if (!warnings || !warnings.length) return el('p', { class: 'no-warnings', text: 'No warnings.' });
  return el('ul', { class: 'warnings' }, ...warnings.map((w) => el('li', { text: w })));
}
