// The screens' client of the HTTP API (docs/api/openapi.yaml): the bearer
// token, JSON calls whose errors carry the server's problem+json message, and
// the event stream.
//
// Auth (docs/ui.md, "Signing in"): the token is typed in once and kept in
// sessionStorage (this tab only, gone when it closes; never in a URL, so it
// cannot end up in a server log, the history or a Referer). EventSource
// cannot send an Authorization header, so the event stream is read with
// fetch() and a streaming body instead, with the same header as every other
// call.
const TOKEN_KEY = 'fleetpick.token';

export function savedToken() {
  return sessionStorage.getItem(TOKEN_KEY);
}
export function saveToken(token) {
  sessionStorage.setItem(TOKEN_KEY, token);
}
export function forgetToken() {
  sessionStorage.removeItem(TOKEN_KEY);
}

// An API failure: status and the problem's detail plus its field errors, as
// one sentence a person can act on.
export class ApiError extends Error {
  constructor(status, problem) {
    const errors = (problem?.errors ?? []).map((e) => (e.detail ?? e.message ?? '') + (e.expected ? ` (expected ${e.expected})` : ''));
    const detail = problem?.detail ?? problem?.title ?? `HTTP ${status}`;
    // The detail usually is the first error's; say each thing once.
    const text = !errors.length ? detail
      : errors.every((e) => e.startsWith(detail)) || errors.some((e) => e.startsWith(detail)) && errors.length === 1 ? errors.join('; ')
        : `${detail}: ${errors.join('; ')}`;
    super(text);
    this.status = status;
    this.problem = problem;
  }
}

// A call that got no answer: the network failed (status 0), or the server
// took longer than the call's timeout (status 0, timedOut). Whether the
// server acted on it is unknown.
export class NoAnswerError extends Error {
  constructor(timedOut, cause) {
    super(timedOut ? 'the server did not answer in time' : `no connection to the server (${cause?.message ?? 'network error'})`);
    this.status = 0;
    this.timedOut = timedOut;
  }
}

// `timeoutMs`: give up after that long (NoAnswerError); none by default.
export async function api(method, path, body, extraHeaders = {}, { timeoutMs = 0 } = {}) {
  const headers = { Accept: 'application/json', ...extraHeaders };
  const token = savedToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  const controller = timeoutMs > 0 ? new AbortController() : null;
  const timer = controller ? setTimeout(() => controller.abort(), timeoutMs) : null;
  let res;
  let data;
  try {
    res = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body), signal: controller?.signal });
    if (res.status === 204) return null;
    const type = res.headers.get('Content-Type') ?? '';
    data = type.includes('json') ? await res.json() : await res.text();
  } catch (err) {
    if (err instanceof SyntaxError) throw new ApiError(res?.status ?? 0, { detail: `the server's answer is not JSON (${err.message})` });
    throw new NoAnswerError(controller?.signal.aborted ?? false, err);
  } finally {
    if (timer) clearTimeout(timer);
  }
  if (!res.ok) throw new ApiError(res.status, typeof data === 'object' ? data : { detail: String(data) });
  return data;
}

// Reads GET /v1/events?types=... until stop() is called, calling
// onEvent(type, data, id) per event; reconnects after an error (the stream
// resumes with the next snapshot, which carries the whole state).
// onStatus(text, ok) says whether it is connected.
export function eventStream(types, onEvent, onStatus) {
  let controller = null;
  let stopped = false;
  let bytes = 0;
  async function run() {
    while (!stopped) {
      controller = new AbortController();
      try {
        const headers = { Accept: 'text/event-stream' };
        const token = savedToken();
        if (token) headers.Authorization = `Bearer ${token}`;
        const res = await fetch(`/v1/events?types=${types.join(',')}`, { headers, signal: controller.signal });
        if (!res.ok) {
          let problem = null;
          try { problem = await res.json(); } catch { /* not JSON */ }
          throw new ApiError(res.status, problem);
        }
        onStatus('live', true);
        const reader = res.body.getReader();
        const decoder = new TextDecoder();
        let buffer = '';
        for (;;) {
          const { value, done } = await reader.read();
          if (done) break;
          bytes += value.byteLength;
          buffer += decoder.decode(value, { stream: true });
          let end;
          while ((end = buffer.indexOf('\n\n')) >= 0) {
            const block = buffer.slice(0, end);
            buffer = buffer.slice(end + 2);
            let type = 'message';
            let id = null;
            const data = [];
            for (const line of block.split('\n')) {
              if (line.startsWith(':')) continue;
              const colon = line.indexOf(':');
              const field = colon < 0 ? line : line.slice(0, colon);
              const val = colon < 0 ? '' : line.slice(colon + 1).replace(/^ /, '');
              if (field === 'event') type = val;
              else if (field === 'data') data.push(val);
              else if (field === 'id') id = val;
            }
            if (data.length) {
              let parsed = null;
              try { parsed = JSON.parse(data.join('\n')); } catch { parsed = null; }
              if (parsed !== null) onEvent(type, parsed, id);
            }
          }
        }
        if (!stopped) onStatus('reconnecting (the stream ended)', false);
      } catch (err) {
        if (stopped) return;
        onStatus(`reconnecting: ${err.message}`, false);
        if (err instanceof ApiError && (err.status === 401 || err.status === 403)) {
          onStatus(err.message, false);
          return;
        }
      }
      await new Promise((r) => setTimeout(r, 2000));
    }
  }
  run();
  return {
    stop() {
      stopped = true;
      controller?.abort();
    },
    bytes: () => bytes,
  };
}

export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') el.className = v;
    else if (k === 'text') el.textContent = v;
    else if (k.startsWith('on')) el.addEventListener(k.slice(2), v);
    else el.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

// The sign-in card both screens start with when no token is saved: one
// password field; the token is checked with GET /v1/site before it is kept.
export function tokenForm(root, title, hint, onSignedIn) {
  const input = h('input', { id: 'token', type: 'password', autocomplete: 'off', spellcheck: 'false', required: true });
  const message = h('p', { class: 'message', role: 'alert', id: 'token-message' });
  const form = h('form', { class: 'card signin', id: 'signin' },
    h('h1', { text: title }),
    h('p', { class: 'sub', text: hint }),
    h('label', { for: 'token', text: 'Access token' }), input,
    h('button', { type: 'submit', class: 'primary', text: 'Sign in' }), message);
  form.addEventListener('submit', async (e) => {
    e.preventDefault();
    saveToken(input.value.trim());
    try {
      const site = await api('GET', '/v1/site');
      form.remove();
      onSignedIn(site);
    } catch (err) {
      forgetToken();
      message.textContent = err.status === 401 ? 'That token is not valid here.' : err.message;
    }
  });
  root.replaceChildren(form);
  input.focus();
}

export function fmtDuration(ms) {
  if (ms === null || ms === undefined || !Number.isFinite(ms)) return '–';
  const s = Math.max(0, Math.round(ms / 1000));
  if (s < 60) return `${s} s`;
  const m = Math.floor(s / 60);
  if (m < 60) return `${m} min ${String(s % 60).padStart(2, '0')} s`;
  return `${Math.floor(m / 60)} h ${String(m % 60).padStart(2, '0')} min`;
}

export function place(loc) {
  if (!loc) return '–';
  const parts = [];
  if (loc.aisle) parts.push(`aisle ${loc.aisle}`);
  if (loc.bay) parts.push(`bay ${loc.bay}`);
  if (loc.side) parts.push(`${loc.side} side`);
  return parts.length ? parts.join(', ') : `fiducial ${loc.fiducial}`;
}
