// REST client for /api/v1: JSON in and out, 422 details kept for the forms.

export const API = '/api/v1';

/** An answer that is not 2xx: status, the server's detail, and a readable message. */
export class ApiError extends Error {
  constructor(status, detail, message) {
    super(message);
    this.status = status;
    this.detail = detail;
  }

  /** The 422 list [{loc, msg, type}], or [] for other errors. */
  get fieldErrors() {
    return Array.isArray(this.detail) ? this.detail : [];
  }
}

export function apiKey() {
  try { return sessionStorage.getItem('spinweb.apiKey') || ''; } catch { return ''; }
}

export function setApiKey(key) {
  try {
    if (key) sessionStorage.setItem('spinweb.apiKey', key); else sessionStorage.removeItem('spinweb.apiKey');
  } catch { /* storage unavailable: the key lasts for this page only */ }
}

function headers(json) {
  const h = { Accept: 'application/json' };
  if (json) h['Content-Type'] = 'application/json';
  const key = apiKey();
  if (key) h['X-API-Key'] = key;
  return h;
}

/** Fetch a path under /api/v1; resolves to the parsed JSON, rejects with ApiError. */
export async function call(method, path, body, { signal } = {}) {
  let res;
  try {
    res = await fetch(API + path, {
      method,
      headers: headers(body !== undefined),
      body: body === undefined ? undefined : JSON.stringify(body),
      signal,
    });
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    throw new ApiError(0, null, `The server did not answer (${err.message}).`);
  }
  const text = await res.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch { data = text; }
  if (!res.ok) {
    const detail = data && typeof data === 'object' ? data.detail : data;
    let message;
    if (res.status === 422 && Array.isArray(detail)) {
      message = detail.map((d) => `${(d.loc || []).filter((p) => p !== 'body').join('.') || 'request'}: ${d.msg}`).join('; ');
    } else if (res.status === 401) {
      message = 'The server needs an API key: set it under "API key" at the top right.';
    } else if (res.status === 404 || res.status === 405) {
      message = `This server does not offer ${method} ${API}${path} (HTTP ${res.status}).`;
    } else {
      message = `HTTP ${res.status}: ${typeof detail === 'string' ? detail : JSON.stringify(detail)}`;
    }
    throw new ApiError(res.status, detail, message);
  }
  return data;
}

export const post = (path, body, opts) => call('POST', path, body, opts);
export const get = (path, opts) => call('GET', path, undefined, opts);

/** Raw text of a GET (e.g. ?format=csv). */
export async function getText(path) {
  const res = await fetch(API + path, { headers: headers(false) });
  if (!res.ok) throw new ApiError(res.status, null, `HTTP ${res.status}`);
  return res.text();
}

/** A GET's body as a Blob (e.g. ?format=vtk, a zip); rejects with ApiError and the detail. */
export async function getBlob(path) {
  const res = await fetch(API + path, { headers: headers(false) });
  if (!res.ok) {
    let detail = null;
    try { detail = (await res.json()).detail; } catch { /* not JSON */ }
    const why = Array.isArray(detail) ? detail.map((d) => d.msg).join('; ') : detail;
    throw new ApiError(res.status, detail, `HTTP ${res.status}${why ? `: ${why}` : ''}`);
  }
  return res.blob();
}
