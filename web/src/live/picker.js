// The picker's screen (/picker; docs/ui.md): sign in with a picker token, log
// in as a picker to a zone, then one task at a time in big type: which robot,
// where, and the line to pick; confirm by scanning the bin, then the SKU (a
// scanner types and ends with Enter; typing works the same). The server
// checks every scan: a refusal shows its message. "Short" reports a line
// with fewer units than asked. Made for one thumb on a phone: every control
// is a large button or field, nothing depends on hover; the scan field has
// the focus whenever a scan is due, so a scanner gun in keyboard mode works
// without a tap. Messages are for the person holding the tablet; the
// server's own sentence follows in small type, for whoever supports them.
import './live.css';
import { api, forgetToken, h, place, savedToken, tokenForm } from './api.js';

// A pick or short gets this long for an answer; after it, the screen says
// the scan is not confirmed and scanning again retries (a pick that did
// count answers "done already", which reads as picked).
const SEND_TIMEOUT_MS = 10000;

const SESSION_KEY = 'fleetpick.picker';
const POLL_MS = 1500;
const REASONS = ['Bin empty', 'Damaged', 'Wrong item in bin', 'Cannot reach'];

const app = document.getElementById('app');
let site = null;
let picker = null;  // {id, label, zone}
let task = null;    // the task reply's task
let step = 'bin';   // 'bin' then 'sku'
let scannedBin = '';
let busy = false;
let pollTimer = null;
let shortOpen = false;
let noTask = null;  // the reply when there is no task: reason and waiting robots
let connectionLost = false;  // the last task poll got no answer: its message goes when one does
let notConfirmed = false;  // a pick or short timed out: its message goes when the line changes
// Bumped by every task poll and every pick or short sent: a poll's reply
// from before the latest of them is stale (it may show a line just picked).
let generation = 0;

function message(text, kind = 'error', detail = '') {
  const el = document.getElementById('message');
  if (!el) return;
  el.replaceChildren(text, detail ? h('small', { class: 'detail', text: `Server: ${detail}` }) : '');
  el.className = `message ${kind}`;
}

// What went wrong, in the picker's words.
function forPicker(err, line = null) {
  const detail = err.message ?? '';
  if (err.status === 0) {
    return err.timedOut ? `No answer from the server in ${SEND_TIMEOUT_MS / 1000} s.` : 'No connection to the server: check the Wi-Fi.';
  }
  if (err.status === 401) return 'This tablet is no longer signed in: use another token.';
  if (err.status === 403 && /^role /.test(detail)) return 'This token cannot log pickers in: ask your supervisor for a picker token.';
  if (/is not logged in/.test(detail)) return 'You are logged out (on another tablet, or by the supervisor). Log in again.';
  if (/is logged in already/.test(detail)) return 'This picker is logged in on another tablet.';
  if (/is (picked|short|packed) already/.test(detail)) return 'This line is done already.';
  if (/short pick/.test(detail) && line) return `Units found must be 0 to ${line.quantity - 1}.`;
  if (/scanned bin/.test(detail)) return 'Wrong bin for this line.';
  if (/scanned SKU/i.test(detail)) return 'Wrong SKU for this line.';
  if (/not in picker .* task/.test(detail)) return 'This line is no longer your task.';
  return 'The server did not accept this.';
}

// Scanned codes compare without regard to case: a scanner set to lower case
// still scans the right bin.
function sameCode(a, b) {
  // A fixed locale: under Turkish rules "i" is not the lower case of "I".
  return a.toLocaleUpperCase('en-US') === b.toLocaleUpperCase('en-US');
}

function focusScan() {
  const input = document.getElementById('scan');
  if (input && !shortOpen && !document.getElementById('scan-form')?.hidden) input.focus();
}

function currentLine() {
  return task?.lines?.[0] ?? null;
}

async function start(siteInfo) {
  site = siteInfo;
  const saved = JSON.parse(sessionStorage.getItem(SESSION_KEY) ?? 'null');
  if (saved) {
    picker = saved;
    renderWork();
    await refresh();
  } else {
    await renderLogin();
  }
}

async function renderLogin(note = '') {
  stopPolling();
  let pickers = [];
  let me = null;
  try {
    [pickers, me] = await Promise.all([
      api('GET', '/v1/pickers').then((reply) => reply.pickers),
      // Only a convenience: the server refuses another picker's actions
      // whatever the screen offers, so without it every picker is offered.
      api('GET', '/v1/me').catch(() => null)]);
  } catch (err) {
    app.replaceChildren(h('p', { class: 'message error', role: 'alert', text: err.message }));
    return;
  }
  // A token bound to one picker may act for no other: offer that one alone.
  const bound = me?.picker ?? null;
  const offered = bound ? pickers.filter((p) => p.picker_id === bound.picker_id) : pickers;
  if (offered.length === 0) note = bound ? `This tablet's token is for picker ${bound.label}, whom the site does not list.` : 'The site lists no pickers.';
  const who = h('select', { id: 'picker-id', class: 'big' },
    offered.map((p) => h('option', { value: String(p.picker_id), text: p.label })));
  const zone = h('select', { id: 'zone', class: 'big' },
    h('option', { value: '', text: 'Whole site' }),
    (site.zones ?? []).map((z) => h('option', { value: String(z), text: `Zone ${z}` })));
  // The zone offered first is the picker's own: the last it picked in, or
  // the one a supervisor gave it since (PUT /v1/pickers/{id}/zone).
  const offerZone = () => {
    const chosen = offered.find((p) => String(p.picker_id) === who.value);
    zone.value = chosen?.zone === null || chosen?.zone === undefined ? '' : String(chosen.zone);
  };
  who.addEventListener('change', offerZone);
  offerZone();
  const form = h('form', { class: 'card login', id: 'login' },
    h('h1', { text: 'Start picking' }),
    h('label', { for: 'picker-id', text: 'Picker' }), who,
    bound ? h('p', { id: 'bound-note', class: 'sub', text: `This tablet's token is for picker ${bound.label}.` }) : null,
    h('label', { for: 'zone', text: 'Zone' }), zone,
    h('button', { type: 'submit', class: 'primary big', id: 'login-button', text: 'Log in', disabled: offered.length === 0 }),
    h('p', { id: 'message', class: 'message', role: 'alert', text: note }),
    h('button', { type: 'button', class: 'plain big', id: 'other-token', text: 'Use another token', onclick: () => { forgetToken(); location.reload(); } }));
  const logIn = async (takeOver) => {
    const id = Number(who.value);
    const body = zone.value === '' ? { zone: null } : { zone: Number(zone.value) };
    document.getElementById('take-over')?.remove();
    try {
      // A tablet that died leaves its picker logged in: this one may end
      // that session and start its own (the robot it was serving waits on).
      // One picking at a robot cannot be logged out: the session is the
      // picker's, not the tablet's, so this tablet carries on with it.
      if (takeOver) {
        let picking = false;
        await api('DELETE', `/v1/pickers/${id}/session`).catch((err) => {
          if (/is picking/.test(err.message)) picking = true;
          else if (!/is not logged in/.test(err.message)) throw err;  // logged out meanwhile: fine
        });
        if (picking) {
          const chosen = offered.find((p) => String(p.picker_id) === who.value);
          picker = { id, label: chosen?.label ?? `#${id}`, zone: chosen?.zone ?? null };
          sessionStorage.setItem(SESSION_KEY, JSON.stringify(picker));
          renderWork();
          message(`${picker.label} is picking at a robot: carry on here.`, 'info');
          await refresh();
          return;
        }
      }
      const session = await api('POST', `/v1/pickers/${id}/session`, body);
      picker = { id, label: session.label, zone: session.zone ?? null };
      sessionStorage.setItem(SESSION_KEY, JSON.stringify(picker));
      renderWork();
      await refresh();
    } catch (err) {
      message(forPicker(err), 'error', err.message);
      if (/is logged in already/.test(err.message)) {
        const label = offered.find((p) => String(p.picker_id) === who.value)?.label ?? 'this picker';
        document.getElementById('message').after(h('button', {
          type: 'button', class: 'warn big', id: 'take-over', text: `Log ${label} out there and in here`, onclick: () => logIn(true),
        }));
      }
    }
  };
  form.addEventListener('submit', (e) => {
    e.preventDefault();
    logIn(false);
  });
  app.replaceChildren(form);
}

function renderWork() {
  const header = h('header', { class: 'picker-bar' },
    h('span', { class: 'who', id: 'who', text: `${picker.label} · ${picker.zone === null ? 'whole site' : `zone ${picker.zone}`}` }),
    h('button', { type: 'button', class: 'plain', id: 'logout', text: 'Log out', onclick: logOut }));
  const form = h('form', { id: 'scan-form', class: 'scan' },
    h('label', { for: 'scan', id: 'scan-label', text: 'Scan the bin' }),
    h('input', { id: 'scan', class: 'big', type: 'text', autocomplete: 'off', autocapitalize: 'characters', spellcheck: 'false', enterkeyhint: 'enter' }),
    h('button', { type: 'submit', class: 'primary big', id: 'scan-button', text: 'Enter' }));
  form.addEventListener('submit', (e) => {
    e.preventDefault();
    onScan();
  });
  app.replaceChildren(header,
    h('section', { id: 'task', class: 'task', 'aria-live': 'polite' }),
    h('p', { id: 'message', class: 'message', role: 'alert' }),
    form,
    h('div', { class: 'actions' },
      h('button', { type: 'button', class: 'warn big', id: 'short', text: 'Short…', onclick: openShort })),
    h('section', { id: 'short-panel', class: 'card short', hidden: true }));
  renderTask();
  focusScan();
}

function renderTask() {
  const box = document.getElementById('task');
  if (!box) return;
  const line = currentLine();
  const form = document.getElementById('scan-form');
  const shortButton = document.getElementById('short');
  box.dataset.lineId = line ? String(line.line_id) : '';
  box.dataset.robot = task ? task.robot_label : '';
  if (!task || !line) {
    form.hidden = true;
    shortButton.hidden = true;
    const waiting = noTask?.waiting ?? [];
    box.replaceChildren(...[
      h('h1', { class: 'none', text: 'No task for you right now' }),
      h('p', { class: 'sub', id: 'no-task-reason', text: noTask?.reason ?? '' }),
      waiting.length ? h('h2', { text: 'Robots waiting' }) : null,
      waiting.length ? h('ul', { class: 'waiting', id: 'waiting' }, waiting.slice(0, 12).map((w) => h('li', {},
        h('b', { text: w.robot_label }), ` ${place(w.location)} · waiting since ${w.waiting_since.slice(11, 19)}`))) : null,
    ].filter(Boolean));
    return;
  }
  form.hidden = false;
  shortButton.hidden = false;
  const more = task.lines.length - 1;
  box.replaceChildren(
    h('h1', { class: 'sr-only', text: `Pick at robot ${task.robot_label}` }),
    h('div', { class: 'robot' }, h('span', { class: 'label', text: 'Robot' }), h('span', { class: 'value', id: 'task-robot', text: task.robot_label })),
    h('div', { class: 'where', id: 'task-where', text: place(task.location) }),
    h('div', { class: 'walk', id: 'task-walk', text: task.walk_m > 0.5 ? `${Math.round(task.walk_m)} m walk` : 'You are at the robot' }),
    h('dl', { class: 'line' },
      h('dt', { text: 'Bin' }), h('dd', { id: 'task-bin', class: step === 'bin' ? 'next' : 'done', text: line.bin }),
      h('dt', { text: 'SKU' }), h('dd', { id: 'task-sku', class: step === 'sku' ? 'next' : '', text: line.sku }),
      h('dt', { text: 'Item' }), h('dd', { id: 'task-description', text: line.description || '—' }),
      h('dt', { text: 'Quantity' }), h('dd', { id: 'task-quantity', class: 'qty', text: `× ${line.quantity}` })),
    h('p', { class: 'sub', text: `Order ${line.external_order_id}${more > 0 ? ` · ${more} more line${more > 1 ? 's' : ''} at this robot` : ''}` }));
  document.getElementById('scan-label').textContent = step === 'bin' ? `Scan the bin (${line.bin})` : `Scan the SKU (${line.sku})`;
}

async function refresh() {
  if (!picker) return;
  stopPolling();
  const mine = ++generation;
  try {
    const reply = await api('GET', `/v1/pickers/${picker.id}/task`, undefined, {}, { timeoutMs: SEND_TIMEOUT_MS });
    // A pick or a later poll went out meanwhile: this reply may be older
    // than what it did, and the one that did it polls again.
    if (mine !== generation) return;
    const before = currentLine()?.line_id;
    if (reply.status === 'task') {
      task = reply.task;
      noTask = null;
    } else {
      task = null;
      noTask = reply;
    }
    const changed = currentLine()?.line_id !== before;
    if (changed) {
      step = 'bin';
      scannedBin = '';
      closeShort();
    }
    if (connectionLost || (notConfirmed && changed)) {
      // The line moved on: whatever the timed-out pick did, "scan again"
      // no longer applies.
      connectionLost = false;
      notConfirmed = false;
      message('', 'info');
    }
    renderTask();
    if (changed) focusScan();
  } catch (err) {
    if (mine !== generation) return;
    if (err.status === 409 || err.status === 404) {
      // Not logged in any more (a server restart, or logged out elsewhere).
      sessionStorage.removeItem(SESSION_KEY);
      picker = null;
      await renderLogin(forPicker(err));
      return;
    }
    connectionLost = err.status === 0;
    message(`${forPicker(err)}${connectionLost ? ' Trying again…' : ''}`, 'error', err.status === 0 ? '' : err.message);
  }
  pollTimer = setTimeout(refresh, POLL_MS);
}

// After a pick or short, which stopped the polls: poll again unless its
// refresh already does (or the picker was logged out meanwhile).
function resumePolling() {
  if (!pollTimer && picker) pollTimer = setTimeout(refresh, POLL_MS);
}

function stopPolling() {
  if (pollTimer) clearTimeout(pollTimer);
  pollTimer = null;
}

function setSending(on) {
  const button = document.getElementById('scan-button');
  if (!button) return;
  button.disabled = on;
  button.textContent = on ? 'Sending…' : 'Enter';
}

async function onScan() {
  const input = document.getElementById('scan');
  const value = input.value.trim();
  if (busy) {
    // Kept in the field: Enter sends it once the last one is answered.
    message('Wait: the last scan is still being sent.', 'info');
    return;
  }
  input.value = '';
  input.focus();
  const line = currentLine();
  if (!value || !line) return;
  if (step === 'bin') {
    if (!sameCode(value, line.bin)) {
      message(`Wrong bin: you scanned ${value}; this line is in ${line.bin}.`);
      return;
    }
    scannedBin = line.bin;
    step = 'sku';
    message('', 'info');
    renderTask();
    return;
  }
  if (!sameCode(value, line.sku)) {
    message(`Wrong SKU: you scanned ${value}; this line is ${line.sku}. Scan the item again.`);
    return;
  }
  busy = true;
  generation++;
  stopPolling();
  notConfirmed = false;
  setSending(true);
  message('Sending…', 'info');
  try {
    await api('POST', `/v1/pickers/${picker.id}/picks`,
      { line_id: line.line_id, bin: scannedBin, sku: line.sku, quantity: line.quantity }, {}, { timeoutMs: SEND_TIMEOUT_MS });
    message(`Picked ${line.quantity} × ${line.sku}`, 'ok');
    task = null;
    step = 'bin';
    scannedBin = '';
    await refresh();
  } catch (err) {
    if (err.status === 0) {
      // Whether it counted is unknown: the SKU step stays, so that the next
      // scan retries it.
      message(`Not confirmed: ${forPicker(err)} Scan the SKU again to retry.`);
      notConfirmed = true;
    } else if (err.status === 409 && /already/.test(err.message)) {
      message(`Picked: this line was done already (an earlier scan counted).`, 'ok');
      task = null;
      step = 'bin';
      scannedBin = '';
      await refresh();
    } else {
      message(`Refused: ${forPicker(err, line)}`, 'error', err.message);
      step = 'bin';
      scannedBin = '';
      renderTask();
    }
  } finally {
    busy = false;
    setSending(false);
    // The polls stopped while it was sent; a refused or unanswered one
    // starts them again (a confirmed one has polled already).
    resumePolling();
  }
}

function openShort() {
  const line = currentLine();
  const panel = document.getElementById('short-panel');
  if (!line || !panel) return;
  shortOpen = true;
  const found = h('input', { id: 'short-found', class: 'big', type: 'number', min: '0', max: String(line.quantity - 1), value: '0', inputmode: 'numeric' });
  panel.replaceChildren(
    h('h2', { text: `Short: ${line.sku} in ${line.bin}` }),
    h('label', { for: 'short-found', text: `Units found (of ${line.quantity})` }), found,
    h('p', { class: 'sub', text: 'Why?' }),
    h('div', { class: 'reasons' }, REASONS.map((reason) => h('button', {
      type: 'button', class: 'big', 'data-reason': reason, text: reason,
      onclick: () => reportShort(line, found.value, reason),
    }))),
    h('button', { type: 'button', class: 'plain big', id: 'short-cancel', text: 'Back', onclick: closeShort }));
  panel.hidden = false;
}

function closeShort() {
  const wasOpen = shortOpen;
  shortOpen = false;
  const panel = document.getElementById('short-panel');
  if (panel) panel.hidden = true;
  if (wasOpen) focusScan();
}

async function reportShort(line, foundText, reason) {
  if (busy) return;
  // An empty field is no count: it must not go out as 0.
  const found = foundText.trim() === '' ? NaN : Number(foundText);
  if (!Number.isInteger(found) || found < 0 || found >= line.quantity) {
    message(`Enter the units you found: a whole number from 0 to ${line.quantity - 1}.`);
    document.getElementById('short-found')?.focus();
    return;
  }
  busy = true;
  generation++;
  stopPolling();
  try {
    await api('POST', `/v1/pickers/${picker.id}/shorts`, { line_id: line.line_id, picked_quantity: found, reason }, {}, { timeoutMs: SEND_TIMEOUT_MS });
    message(`Reported short: ${line.sku} (${found} of ${line.quantity}, ${reason.toLowerCase()})`, 'ok');
    closeShort();
    task = null;
    await refresh();
  } catch (err) {
    if (err.status === 0) message(`Not confirmed: ${forPicker(err)} Tap the reason again to retry.`);
    else if (err.status === 409 && /already/.test(err.message)) {
      message('Reported: this line was done already (an earlier tap counted).', 'ok');
      closeShort();
      task = null;
      await refresh();
    } else message(`Refused: ${forPicker(err, line)}`, 'error', err.message);
  } finally {
    busy = false;
    resumePolling();
  }
}

async function logOut() {
  stopPolling();
  try {
    await api('DELETE', `/v1/pickers/${picker.id}/session`);
  } catch (err) {
    // Logged out already: fine.
    if (err.status !== 409) message(forPicker(err), 'error', err.message);
  }
  sessionStorage.removeItem(SESSION_KEY);
  picker = null;
  task = null;
  await renderLogin();
}

window.__fleetpickPicker = { state: () => ({ picker, task, step, shortOpen }) };
// A viewer's or the WMS's token opens the site but may not log pickers in:
// say so at sign in, not at the first log in.
async function signedIn(siteInfo) {
  const me = await api('GET', '/v1/me').catch(() => null);
  if (me && !['picker', 'admin'].includes(me.role)) {
    forgetToken();
    tokenForm(app, 'fleetpick picker', `That is a ${me.role} token: the picker screen needs a picker token.`, signedIn);
    return;
  }
  await start(siteInfo);
}

if (savedToken()) {
  api('GET', '/v1/site').then(signedIn, () => {
    forgetToken();
    tokenForm(app, 'fleetpick picker', 'Sign in with your picker token.', signedIn);
  });
} else {
  tokenForm(app, 'fleetpick picker', 'Sign in with your picker token.', signedIn);
}
