// The contract test: every JSON body the real `fleetpick serve` sends is
// checked against the schema docs/api/openapi.yaml declares for its
// operation and status code (docs/testing.md, "The OpenAPI contract").
//
//   node tests/server/openapi_contract_test.mjs --fleetpick BIN [--document FILE]
//
// It starts the twin (simulated robots, --pickers people, --orders api,
// embedded SQLite in a temporary state dir, port 0) and drives it through a
// session: orders and batches submitted (held ones too), listed, filtered,
// looked up, changed and cancelled; a picker logs in, gets tasks, confirms
// picks (one wrong scan) and reports a short until the order is packed;
// robots paused and resumed; dwell settings read and changed; zones, visits,
// KPIs, site, layout, health, metrics (text: its schema is not checked) and
// the document; the screens (200, then 304); a forced skip; and the errors
// 400/401/403/404/409/413/415/422/503, each a problem body (and those of an
// unknown path, 404, and method, 405, which no operation has). Meanwhile it
// reads /v1/events and checks every event's data against its *Event schema.
//
// Then a second server, the default twin (simulated pickers walking and
// picking, the scenario's demo orders), is read until a picker has walked,
// picked and served a visit.
//
// What "matches" means, for every response:
//   - its status is one the document declares for the operation;
//   - every header the document names for that response is sent and fits
//     its schema;
//   - its Content-Type is one declared for that status (none: no body);
//   - a JSON body validates (Ajv, JSON Schema 2020-12, formats on) against
//     the declared schema with every $ref resolved, and with every object
//     schema that lists properties CLOSED: a member the document does not
//     describe is a failure, unless the schema says additionalProperties
//     itself (the layout does). The document leaves response objects open,
//     rightly for clients (a new member must not break them), but a member
//     the server sends and the document does not describe is drift this
//     test exists to catch.
// And the other way round: every operation of the document must have been
// called and have answered a success status at least once, so that a new
// route cannot escape the test; the statuses seen per operation are
// printed.
//
// --document FILE validates against FILE instead of the document the
// server serves at /v1/openapi.yaml (for trying a mutated document without
// a rebuild). Every wait is on a condition with a deadline, never a sleep.
// ajv, ajv-formats and js-yaml come from web/node_modules
// (FLEETPICK_WEB_DIR overrides where web/ is).
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

import { startServe, stopServe } from '../web/serve_process.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const webDir = process.env.FLEETPICK_WEB_DIR ?? resolve(here, '../../web');
const require = createRequire(join(webDir, 'package.json'));
const Ajv2020 = require('ajv/dist/2020').default;
const addFormats = require('ajv-formats').default ?? require('ajv-formats');
const yaml = require('js-yaml');

const TOKENS = {
  viewer: 'viewer-token-contract-test-0001',
  picker: 'picker-token-contract-test-0001',
  wms: 'wms-token-contract-test-0000001',
  admin: 'admin-token-contract-test-00001',
};
// A tablet's token bound to picker P02 (the role picker@P02).
const BOUND = { name: 'tablet-2', role: 'picker@P02', token: 'tablet-token-contract-test-0002' };
const MAX_BODY = 65536;
const LONG = 60_000; // a deadline for one condition on a loaded 2-core machine
const WATCHDOG = 280_000; // the whole test; CTest's TIMEOUT is above it

const failures = [];
const fail = (message) => failures.push(message);
const check = (ok, message) => {
  if (!ok) fail(message);
  return ok;
};
const log = (text) => console.log(`openapi_contract: ${text}`);

function parseArgs(argv) {
  const out = { fleetpick: null, document: null };
  for (let i = 0; i < argv.length; i++) {
    if (argv[i] === '--fleetpick') out.fleetpick = argv[++i];
    else if (argv[i] === '--document') out.document = argv[++i];
    else throw new Error(`unexpected argument ${argv[i]}`);
  }
  if (!out.fleetpick) throw new Error('usage: openapi_contract_test.mjs --fleetpick BIN [--document FILE]');
  return out;
}

// ------------------------------------------------------------ the document --

const METHODS = ['get', 'put', 'post', 'delete', 'patch', 'head', 'options'];
const ROOT = 'urn:fleetpick:openapi';
const isJsonMedia = (media) => media === 'application/json' || /\+json$/.test(media);

// A copy of a schema with '#/components/schemas/X' refs pointing into ROOT's
// $defs, and every object schema that lists properties but says nothing of
// others closed (unevaluatedProperties: false, which sees through allOf,
// oneOf and $ref, where additionalProperties would not). Walks schema
// positions only, so a property named "properties" or "type" is not taken
// for a keyword.
function prepare(schema, { close }) {
  if (Array.isArray(schema) || schema === null || typeof schema !== 'object') return schema;
  const out = {};
  for (const [key, value] of Object.entries(schema)) {
    if (key === '$ref') {
      const m = /^#\/components\/schemas\/(.+)$/.exec(value);
      if (!m) throw new Error(`$ref ${value}: only #/components/schemas/... refs are supported in schemas`);
      out.$ref = `${ROOT}#/$defs/${m[1]}`;
    } else if (['properties', 'patternProperties', '$defs', 'dependentSchemas'].includes(key)) {
      out[key] = Object.fromEntries(Object.entries(value).map(([k, v]) => [k, prepare(v, { close })]));
    } else if (['allOf', 'anyOf', 'oneOf', 'prefixItems'].includes(key)) {
      out[key] = value.map((v) => prepare(v, { close }));
    } else if (['items', 'additionalProperties', 'unevaluatedProperties', 'unevaluatedItems', 'not', 'if',
      'then', 'else', 'contains', 'propertyNames'].includes(key)) {
      out[key] = typeof value === 'object' ? prepare(value, { close }) : value;
    } else {
      out[key] = value;
    }
  }
  if (close && out.properties && !('additionalProperties' in out) && !('unevaluatedProperties' in out)) {
    out.unevaluatedProperties = false;
  }
  return out;
}

// Follows a '#/components/<kind>/<name>' ref in the document (responses,
// parameters), not a schema ref.
function deref(doc, node) {
  let seen = 0;
  while (node && node.$ref) {
    if (++seen > 10) throw new Error(`$ref loop at ${node.$ref}`);
    const m = /^#\/(.+)$/.exec(node.$ref);
    if (!m) throw new Error(`$ref ${node.$ref}: only local refs are supported`);
    node = m[1].split('/').reduce((at, part) => at?.[part.replace(/~1/g, '/').replace(/~0/g, '~')], doc);
    if (node === undefined) throw new Error(`$ref ${m[0]} does not resolve`);
  }
  return node;
}

// Every operation of the document with a validator per status and JSON
// media type, its request body's validator, and one per event schema.
function compileDocument(doc) {
  const ajv = new Ajv2020({ allErrors: true, strict: true, strictTypes: false });
  addFormats(ajv);
  // OpenAPI's own annotations in schemas.
  ajv.addVocabulary(['example', 'discriminator', 'xml', 'externalDocs']);
  const schemas = doc.components?.schemas ?? {};
  ajv.addSchema({
    $id: ROOT,
    $defs: Object.fromEntries(Object.entries(schemas).map(([name, s]) => [name, prepare(s, { close: true })])),
  });
  // Request bodies are checked as the document states them (they close
  // themselves with additionalProperties: false); their refs reach the
  // closed component schemas, which only matters for ones in responses too.
  const operations = [];
  for (const [template, item] of Object.entries(doc.paths ?? {})) {
    const pattern = new RegExp(`^${template.replace(/[.*+?^$()|[\]\\]/g, '\\$&').replace(/\\?\{[^}]+\\?\}/g, '[^/]+')}$`);
    for (const method of METHODS) {
      const op = item[method];
      if (!op) continue;
      const entry = {
        id: op.operationId ?? `${method.toUpperCase()} ${template}`,
        method: method.toUpperCase(),
        template,
        pattern,
        responses: {},
        headers: {}, // status -> [{name, validate}]
        request: null,
        seen: new Map(), // status -> count
      };
      for (const [status, raw] of Object.entries(op.responses ?? {})) {
        const response = deref(doc, raw);
        const content = {};
        for (const [media, body] of Object.entries(response.content ?? {})) {
          content[media] = isJsonMedia(media) && body.schema
            ? ajv.compile(prepare(body.schema, { close: true }))
            : null;
        }
        entry.responses[status] = content;
        entry.headers[status] = Object.entries(response.headers ?? {}).map(([name, h]) => ({
          name,
          validate: deref(doc, h).schema ? ajv.compile(prepare(deref(doc, h).schema, { close: true })) : null,
        }));
      }
      const json = deref(doc, op.requestBody ?? null)?.content?.['application/json']?.schema;
      if (json) entry.request = ajv.compile(prepare(json, { close: false }));
      operations.push(entry);
    }
  }
  const events = {};
  for (const name of Object.keys(schemas)) {
    const m = /^(.+)Event$/.exec(name);
    if (!m) continue;
    const type = m[1].replace(/([a-z0-9])([A-Z])/g, '$1_$2').toLowerCase(); // PickConfirmed -> pick_confirmed
    events[type] = { name, validate: ajv.getSchema(`${ROOT}#/$defs/${name}`), count: 0 };
  }
  return { operations, events, problem: ajv.getSchema(`${ROOT}#/$defs/Problem`) };
}

const describeErrors = (errors) => errors.slice(0, 8).map((e) =>
  `${e.instancePath || '/'} ${e.message}${e.params && Object.keys(e.params).length ? ` ${JSON.stringify(e.params)}` : ''}`).join('; ');
const snippet = (text) => (text.length > 400 ? `${text.slice(0, 400)}...` : text);

// --------------------------------------------------------------- the server --

function startServer(bin, args) {
  return startServe(bin, args, {
    tokens: [...Object.entries(TOKENS).map(([role, t]) => `${role}:${role}:${t}`),
      `${BOUND.name}:${BOUND.role}:${BOUND.token}`].join(','),
    prefix: 'fleetpick-contract-',
    timeoutMs: LONG,
  });
}

const stopServer = stopServe;

// ---------------------------------------------------------- checked calls --

class Contract {
  constructor(server, compiled) {
    this.server = server;
    this.operations = compiled.operations;
    this.events = compiled.events;
    this.problem = compiled.problem;
    this.validated = 0;
  }

  operation(method, path) {
    return this.operations.find((op) => op.method === method && op.pattern.test(path));
  }

  // One request; every response is checked against the document. `expect`
  // is the status (or list of statuses) this step of the session needs;
  // another one is a failure too, since the session would no longer be the
  // one described. Returns {status, headers, text, body}.
  // `outside`: a request no operation takes (an unknown path, a method the
  // path does not take): its error is still a Problem.
  async call(role, method, path, { body, raw, contentType, headers = {}, expect, note, outside } = {}) {
    const h = { ...headers };
    if (role) h.Authorization = `Bearer ${TOKENS[role] ?? role}`;
    let payload;
    if (raw !== undefined) payload = raw;
    else if (body !== undefined) payload = JSON.stringify(body);
    if (payload !== undefined || contentType) h['Content-Type'] = contentType ?? 'application/json';
    const res = await fetch(this.server.url + path, { method, headers: h, body: payload, signal: AbortSignal.timeout(LONG) });
    const text = await res.text();
    const what = `${method} ${path}${note ? ` (${note})` : ''}`;
    const out = { status: res.status, headers: res.headers, text, body: null };
    const pathname = new URL(path, this.server.url).pathname;
    const op = this.operation(method, pathname);
    if (outside || !op) {
      if (!check(outside && !op, `${what}: ${op ? `${op.id} takes it` : 'no operation of the document takes it'}`)) return out;
      const media = (res.headers.get('content-type') ?? '').split(';')[0].trim();
      check(expect === undefined || [expect].flat().includes(res.status), `${what}: status ${res.status}, the session needs ${expect}`);
      if (!check(media === 'application/problem+json', `${what}: ${res.status} ${media}, not a problem`)) return out;
      out.body = JSON.parse(text);
      ++this.validated;
      check(this.problem(out.body), `${what}: ${res.status}: not a Problem: ${describeErrors(this.problem.errors ?? [])}; body: ${snippet(text)}`);
      return out;
    }
    op.seen.set(res.status, (op.seen.get(res.status) ?? 0) + 1);
    const wanted = expect === undefined ? null : [expect].flat();
    if (wanted && !wanted.includes(res.status)) {
      fail(`${what}: status ${res.status}, the session needs ${wanted.join(' or ')}: ${snippet(text)}`);
    }
    const key = [String(res.status), `${String(res.status)[0]}XX`, 'default'].find((k) => op.responses[k]);
    const declared = op.responses[key];
    if (!declared) {
      fail(`${op.id}: ${what}: status ${res.status} is not declared (declared: ${Object.keys(op.responses).join(', ')})`);
      return out;
    }
    // Every header the document names for this response is sent, and
    // fits its schema (an integer header read as a number).
    for (const { name, validate } of op.headers[key]) {
      const value = res.headers.get(name);
      if (!check(value !== null, `${op.id} ${res.status}: ${what}: no ${name} header`) || !validate) continue;
      const typed = /^-?\d+$/.test(value) && validate.schema?.type === 'integer' ? Number(value) : value;
      check(validate(typed), `${op.id} ${res.status}: ${what}: header ${name}: '${value}': ${describeErrors(validate.errors ?? [])}`);
    }
    const media = (res.headers.get('content-type') ?? '').split(';')[0].trim().toLowerCase();
    const medias = Object.keys(declared);
    if (medias.length === 0) {
      check(text === '', `${op.id} ${res.status}: ${what}: the document declares no body, got ${media || 'no type'}: ${snippet(text)}`);
      return out;
    }
    if (!check(medias.includes(media), `${op.id} ${res.status}: ${what}: Content-Type '${media}', declared: ${medias.join(', ')}`)) return out;
    const validate = declared[media];
    if (!isJsonMedia(media)) return out;
    try {
      out.body = JSON.parse(text);
    } catch (e) {
      fail(`${op.id} ${res.status}: ${what}: not JSON (${e.message}): ${snippet(text)}`);
      return out;
    }
    if (validate) {
      ++this.validated;
      if (!validate(out.body)) {
        fail(`${op.id} ${res.status} ${media}: ${what}: ${describeErrors(validate.errors)}; body: ${snippet(text)}`);
      }
    }
    // A body the server took must be one the document allows: else the
    // document's request schema is stricter than the server (or wrong).
    if (op.request && payload !== undefined && raw === undefined && res.status < 300 && !op.request(body)) {
      fail(`${op.id}: ${what}: the server took (${res.status}) a body the document's request schema refuses: ${describeErrors(op.request.errors)}`);
    }
    return out;
  }

  // Asks GET path again until done(body) holds or the deadline passes.
  async poll(role, path, done, what, deadline = LONG) {
    const until = Date.now() + deadline;
    let last = null;
    while (Date.now() < until) {
      const r = await this.call(role, 'GET', path, { expect: 200 });
      last = r.body;
      if (r.status === 200 && done(r.body)) return r.body;
    }
    fail(`timed out (${deadline} ms) waiting for ${what} on ${path}; last: ${snippet(JSON.stringify(last))}`);
    return last;
  }
}

// The event stream: read in the background, each event's data checked
// against its schema as it comes. stop() hangs up and waits for the reader.
function openEvents(contract, role, query = '') {
  const abort = new AbortController();
  const events = [];
  let waiters = [];
  const path = `/v1/events${query}`;
  const op = contract.operation('GET', '/v1/events');
  const handle = (block) => {
    let type = 'message';
    let id = null;
    const data = [];
    for (const line of block.split('\n')) {
      if (line === '' || line.startsWith(':')) continue;
      const colon = line.indexOf(':');
      const field = colon < 0 ? line : line.slice(0, colon);
      const value = colon < 0 ? '' : line.slice(colon + 1).replace(/^ /, '');
      if (field === 'event') type = value;
      else if (field === 'data') data.push(value);
      else if (field === 'id') id = value;
    }
    if (data.length === 0) return;
    const text = data.join('\n');
    const schema = contract.events[type];
    if (!check(schema, `event ${type} (id ${id}): the document has no ${type}Event schema`)) return;
    // A dropped notice is no event of the hub's and has no sequence number.
    if (type !== 'dropped') check(id !== null && /^\d+$/.test(id), `event ${type}: id '${id}' is not a sequence number`);
    let body;
    try {
      body = JSON.parse(text);
    } catch (e) {
      fail(`event ${type} (id ${id}): data is not JSON (${e.message}): ${snippet(text)}`);
      return;
    }
    ++schema.count;
    ++contract.validated;
    if (!schema.validate(body)) fail(`event ${type} (${schema.name}, id ${id}): ${describeErrors(schema.validate.errors)}; data: ${snippet(text)}`);
    events.push({ type, id: Number(id), body });
    for (const w of waiters) w();
  };
  const done = (async () => {
    let res;
    try {
      res = await fetch(contract.server.url + path, { headers: { Authorization: `Bearer ${TOKENS[role]}` }, signal: abort.signal });
    } catch (e) {
      if (!abort.signal.aborted) fail(`GET ${path}: ${e.message}`);
      return;
    }
    op.seen.set(res.status, (op.seen.get(res.status) ?? 0) + 1);
    const media = (res.headers.get('content-type') ?? '').split(';')[0].trim();
    if (!check(res.status === 200 && media === 'text/event-stream', `GET ${path}: ${res.status} ${media}`)) return;
    const decoder = new TextDecoder();
    let buffer = '';
    try {
      for await (const chunk of res.body) {
        buffer += decoder.decode(chunk, { stream: true }).replace(/\r\n?/g, '\n');
        let end;
        while ((end = buffer.indexOf('\n\n')) >= 0) {
          handle(buffer.slice(0, end));
          buffer = buffer.slice(end + 2);
        }
      }
    } catch (e) {
      if (!abort.signal.aborted) fail(`GET ${path}: the stream broke: ${e.message}`);
    }
  })();
  return {
    events,
    // Resolves with the first event (from index `from` on) that fits, or
    // null at the deadline.
    async waitFor(fits, what, from = 0, deadline = LONG) {
      const until = Date.now() + deadline;
      for (;;) {
        const found = events.slice(from).find(fits);
        if (found) return found;
        const left = until - Date.now();
        if (left <= 0) {
          fail(`timed out (${deadline} ms) waiting for event: ${what}`);
          return null;
        }
        await new Promise((r) => {
          const t = setTimeout(r, left);
          waiters.push(() => { clearTimeout(t); r(); });
        });
        waiters = [];
      }
    },
    async stop() {
      abort.abort();
      await done;
    },
  };
}

// ---------------------------------------------------------------- session --

const order = (externalId, lines, extra = {}) => ({
  external_id: externalId,
  lines: lines.map(([sku, quantity]) => ({ sku, quantity })),
  ...extra,
});

async function session(c) {
  const json = { expect: 200 };
  // Public routes and the document.
  await c.call(null, 'GET', '/healthz', json);
  await c.call(null, 'GET', '/v1/openapi.yaml', json);
  for (const screen of ['/', '/picker']) {
    const page = await c.call(null, 'GET', screen, json);
    const etag = page.headers.get('etag');
    if (check(etag, `GET ${screen}: no ETag`)) await c.call(null, 'GET', screen, { headers: { 'If-None-Match': etag }, expect: 304 });
  }
  await c.call('viewer', 'GET', '/metrics', json);

  // Errors that need no site state: each body is a Problem.
  await c.call(null, 'GET', '/v1/robots', { expect: 401, note: 'no token' });
  await c.call('not-a-token-0123456789abcdef', 'GET', '/v1/site', { expect: 401, note: 'unknown token' });
  await c.call(null, 'GET', '/metrics', { expect: 401 });
  await c.call(null, 'GET', '/healthz?verbose=1', { expect: 400, note: 'unknown query parameter' });
  await c.call(null, 'GET', '/v1/openapi.yaml?x=1', { expect: 400 });
  await c.call('viewer', 'GET', '/metrics?x=1', { expect: 400 });
  await c.call('viewer', 'GET', '/v1/orders?stat=queued', { expect: 400, note: 'misspelt parameter' });
  await c.call('viewer', 'GET', '/v1/orders?limit=1&limit=2', { expect: 400, note: 'parameter twice' });
  await c.call('viewer', 'GET', '/v1/orders?state=shipped', { expect: 400 });
  await c.call('viewer', 'GET', '/v1/orders/abc', { expect: 400, note: 'path id' });
  await c.call('viewer', 'GET', '/v1/events?types=nope', { expect: 400 });
  await c.call('viewer', 'GET', '/v1/visits?limit=0', { expect: 400 });
  await c.call('viewer', 'GET', '/v1/orders/999999', { expect: 404 });
  await c.call('viewer', 'GET', '/v1/no-such-route', { expect: 404, outside: true });
  await c.call('wms', 'DELETE', '/v1/orders', { expect: 405, outside: true });
  await c.call('viewer', 'GET', '/v1/robots/9999', { expect: 404 });
  await c.call('viewer', 'GET', '/v1/pickers/9999', { expect: 404 });
  await c.call('viewer', 'GET', '/v1/visits?robot=9999', { expect: 404 });
  await c.call('viewer', 'POST', '/v1/orders', { body: order('X-1', [['SKU000370', 1]]), headers: { 'Idempotency-Key': 'forbidden' }, expect: 403 });
  await c.call('wms', 'POST', '/v1/robots/0/pause', { expect: 403 });
  await c.call('wms', 'POST', '/v1/orders', { body: order('X-2', [['SKU000370', 1]]), expect: 400, note: 'no Idempotency-Key' });
  await c.call('wms', 'POST', '/v1/orders', { raw: '{"external_id": ', headers: { 'Idempotency-Key': 'malformed' }, expect: 400, note: 'malformed JSON' });
  await c.call('wms', 'POST', '/v1/orders', { body: { ...order('X-3', [['SKU000370', 0]]), priorty: 1 }, headers: { 'Idempotency-Key': 'invalid' }, expect: 400, note: 'several bad fields' });
  await c.call('wms', 'POST', '/v1/orders', { raw: 'external_id=X-4', contentType: 'text/plain', headers: { 'Idempotency-Key': 'text' }, expect: 415 });
  await c.call('wms', 'POST', '/v1/orders', { raw: ' '.repeat(MAX_BODY + 10), headers: { 'Idempotency-Key': 'big' }, expect: 413 });
  await c.call('wms', 'POST', '/v1/orders', { body: order('X-5', [['NO-SUCH-SKU', 1]]), headers: { 'Idempotency-Key': 'unknown-sku' }, expect: 422 });
  await c.call('wms', 'POST', '/v1/order-batches', { body: { orders: [order('XB-1', [['SKU000370', 1]]), order('XB-2', [['NOPE', 1]])] }, headers: { 'Idempotency-Key': 'batch-bad' }, expect: 422 });
  await c.call('wms', 'POST', '/v1/order-batches', { body: { orders: [] }, headers: { 'Idempotency-Key': 'batch-empty' }, expect: 400 });

  // The site as everyone sees it.
  const site = (await c.call('viewer', 'GET', '/v1/site', json)).body;
  const me = (await c.call('picker', 'GET', '/v1/me', json)).body;
  if (me.name !== 'picker' || me.role !== 'picker' || me.picker !== null)
    fail(`GET /v1/me with the shared picker token: ${JSON.stringify(me)}, expected picker/picker/null`);
  const bound = (await c.call(BOUND.token, 'GET', '/v1/me', json)).body;
  if (bound.name !== BOUND.name || bound.picker?.label !== 'P02' || bound.picker?.picker_id !== 1)
    fail(`GET /v1/me with a token bound to P02: ${JSON.stringify(bound)}, expected tablet-2 and P02 (id 1)`);
  await c.call('picker', 'GET', '/v1/layout', json);
  await c.call('viewer', 'GET', '/v1/robots', json);
  await c.call('viewer', 'GET', '/v1/robots/0', json);
  await c.call('viewer', 'GET', '/v1/pickers', json);
  await c.call('viewer', 'GET', '/v1/pickers/0', json);
  await c.call('viewer', 'GET', '/v1/kpis', json);
  const history = (await c.call('viewer', 'GET', '/v1/kpis/history', json)).body;
  if (history?.interval_ms !== 5000 || !Array.isArray(history?.points))
    fail(`GET /v1/kpis/history: ${JSON.stringify(history)?.slice(0, 200)}, expected samples every 5000 ms`);
  await c.call('viewer', 'GET', '/v1/visits', json);
  await c.call('viewer', 'GET', '/v1/settings/dwell', json);
  await c.call('viewer', 'GET', '/v1/orders', json);

  // Orders: one, idempotent; a batch; held ones (an hour of site time:
  // certainly queued, so cancels and changes are certain).
  const now = Date.parse(site?.now ?? new Date().toISOString());
  const later = new Date(now + 3600_000).toISOString();
  const first = await c.call('wms', 'POST', '/v1/orders', { body: order('SO-1', [['SKU000370', 1], ['SKU000149', 2]], { priority: 1, due: later }), headers: { 'Idempotency-Key': 'so-1' }, expect: 201 });
  await c.call('wms', 'POST', '/v1/orders', { body: order('SO-1', [['SKU000370', 1], ['SKU000149', 2]], { priority: 1, due: later }), headers: { 'Idempotency-Key': 'so-1' }, expect: 200, note: 'replayed' });
  await c.call('wms', 'POST', '/v1/orders', { body: order('SO-1', [['SKU000370', 1]]), headers: { 'Idempotency-Key': 'so-1-again' }, expect: 409, note: 'external_id under another key' });
  const batch = { orders: [order('SB-1', [['SKU000329', 1]]), order('SB-2', [['SKU000392', 1]], { release_at: null })] };
  await c.call('wms', 'POST', '/v1/order-batches', { body: batch, headers: { 'Idempotency-Key': 'sb' }, expect: 201 });
  await c.call('wms', 'POST', '/v1/order-batches', { body: batch, headers: { 'Idempotency-Key': 'sb' }, expect: 200, note: 'replayed' });
  await c.call('wms', 'POST', '/v1/order-batches', { body: { orders: [order('SB-3', [['SKU000329', 1]])] }, headers: { 'Idempotency-Key': 'sb' }, expect: 409, note: 'key reused' });
  const held = await c.call('wms', 'POST', '/v1/order-batches', {
    body: { orders: [order('SH-1', [['SKU000149', 1]], { release_at: later }), order('SH-2', [['SKU000149', 2], ['SKU000370', 1]], { release_at: later, due: null })] },
    headers: { 'Idempotency-Key': 'sh' },
    expect: 201,
  });
  const [h1, h2] = (held.body?.orders ?? []).map((o) => o.order_id);
  await c.call('wms', 'PATCH', `/v1/orders/${h1}`, { body: { priority: 7, due: later }, expect: 200 });
  await c.call('wms', 'PATCH', `/v1/orders/${h1}`, { body: { due: null }, expect: 200 });
  await c.call('wms', 'PATCH', `/v1/orders/${h1}`, { body: {}, expect: 400, note: 'nothing to change' });
  await c.call('wms', 'PATCH', '/v1/orders/999999', { body: { priority: 1 }, expect: 404 });
  await c.call('wms', 'POST', `/v1/orders/${h2}/cancel`, { expect: 200 });
  await c.call('wms', 'POST', `/v1/orders/${h2}/cancel`, { expect: 409, note: 'cancelled already' });
  await c.call('wms', 'PATCH', `/v1/orders/${h2}`, { body: { priority: 2 }, expect: 409, note: 'cancelled' });
  await c.call('wms', 'POST', '/v1/orders/999999/cancel', { expect: 404 });
  await c.call('viewer', 'GET', `/v1/orders/${h1}`, json);
  await c.call('viewer', 'GET', '/v1/orders?limit=2', json);
  await c.call('viewer', 'GET', `/v1/orders?after=${h1}&limit=500`, json);
  await c.call('viewer', 'GET', '/v1/orders?state=cancelled', json);
  await c.call('viewer', 'GET', '/v1/orders?state=queued&limit=1', json);
  await c.call('wms', 'GET', '/v1/orders?external_id=SO-1', json);
  await c.call('wms', 'GET', '/v1/orders?external_id=NO-SUCH', json);
  const feed = await c.call('wms', 'GET', '/v1/orders?changed_after=0&limit=2', json);
  const cursor = feed.body?.next_changed_after;
  if (!Number.isInteger(cursor) || cursor < 1) {
    fail(`GET /v1/orders?changed_after=0: next_changed_after ${JSON.stringify(cursor)}, expected >= 1`);
  }
  await c.call('wms', 'GET', `/v1/orders?changed_after=${cursor}&state=queued`, json);
  await c.call('wms', 'GET', `/v1/orders?changed_after=${cursor}&after=1`, { expect: 400, note: 'two cursors' });
  return { site, first: first.body, held: h1 };
}

// A picker logs in, serves every task it gets until SO-1 is packed: one
// wrong scan (422), the SKU000149 line short, the rest confirmed.
async function pickerFlow(c, stream, so1) {
  const me = '/v1/pickers/0';
  await c.call('picker', 'GET', `${me}/task`, { expect: 409, note: 'not logged in' });
  await c.call('picker', 'DELETE', `${me}/session`, { expect: 409, note: 'not logged in' });
  await c.call('picker', 'POST', '/v1/pickers/9999/session', { body: {}, expect: 404 });
  await c.call('viewer', 'POST', `${me}/session`, { body: {}, expect: 403 });
  await c.call('picker', 'POST', `${me}/session`, { body: { zone: null }, expect: 201 });
  await c.call('picker', 'POST', `${me}/session`, { expect: 409, note: 'logged in already; no body' });
  await c.call('picker', 'POST', `${me}/session`, { body: { zone: 'a' }, expect: 400 });
  await c.call('viewer', 'GET', me, { expect: 200 });
  let refused = 0, confirmed = 0, shorted = 0, tasks = 0;
  const until = Date.now() + 2 * LONG;
  let packed = null;
  while (Date.now() < until) {
    const o = await c.call('viewer', 'GET', `/v1/orders/${so1}`, { expect: 200 });
    if (o.body?.state === 'packed') {
      packed = o.body;
      break;
    }
    const task = await c.call('picker', 'GET', `${me}/task`, { expect: 200 });
    if (task.body?.status !== 'task') continue;
    ++tasks;
    for (const line of task.body.task.lines) {
      const ours = line.order_id === so1;
      if (ours && refused === 0) {
        const wrong = { line_id: line.line_id, bin: line.bin, sku: line.sku === 'SKU000370' ? 'SKU000392' : 'SKU000370', quantity: line.quantity };
        await c.call('picker', 'POST', `${me}/picks`, { body: wrong, expect: 422, note: 'wrong SKU scanned' });
        await c.call('picker', 'POST', `${me}/picks`, { body: { ...wrong, sku: 'NO-SUCH-SKU' }, expect: 422, note: 'unknown SKU scanned' });
        await c.call('picker', 'POST', `${me}/picks`, { body: { line_id: line.line_id }, expect: 400 });
        await c.call('picker', 'POST', `${me}/shorts`, { body: { line_id: line.line_id, reason: '' }, expect: 400 });
        ++refused;
      }
      if (ours && line.sku === 'SKU000149') {
        const r = await c.call('picker', 'POST', `${me}/shorts`, { body: { line_id: line.line_id, picked_quantity: 1, reason: 'bin empty' }, expect: 200 });
        if (r.status === 200) ++shorted;
        await c.call('picker', 'POST', `${me}/shorts`, { body: { line_id: line.line_id, reason: 'again' }, expect: 409, note: 'done already' });
        continue;
      }
      const pick = { line_id: line.line_id, bin: line.bin, sku: line.sku, quantity: line.quantity };
      const r = await c.call('picker', 'POST', `${me}/picks`, { body: pick, expect: 200 });
      if (ours && r.status === 200) ++confirmed;
      if (ours) await c.call('picker', 'POST', `${me}/picks`, { body: pick, expect: 409, note: 'done already' });
    }
  }
  check(packed, `SO-1 (order ${so1}) was not packed within ${2 * LONG} ms`);
  check(refused === 1 && confirmed === 1 && shorted === 1, `SO-1: ${refused} refused, ${confirmed} confirmed, ${shorted} shorted (1 each expected)`);
  log(`picker flow: ${tasks} task(s) served; SO-1 packed with ${packed?.lines?.filter((l) => l.state === 'short').length} short line(s)`);
  // A line that is in no task of this picker's (the order is packed).
  const line = packed?.lines?.[0]?.line_id ?? 0;
  await c.call('picker', 'POST', `${me}/picks`, { body: { line_id: line, bin: 'X', sku: 'SKU000370', quantity: 1 }, expect: [403, 409], note: 'a line not in the task' });
  await c.call('wms', 'POST', `/v1/orders/${so1}/cancel`, { expect: 409, note: 'packed' });
  await c.call('wms', 'PATCH', `/v1/orders/${so1}`, { body: { priority: 3 }, expect: 409, note: 'packed' });
  await c.call('viewer', 'GET', '/v1/orders?state=packed', { expect: 200 });
  await c.call('viewer', 'GET', '/v1/visits?limit=5&robot=0', { expect: 200 });
  await c.call('viewer', 'GET', '/v1/visits', { expect: 200 });
  await c.call('picker', 'GET', `${me}/task`, { expect: 200 });
  await c.call('picker', 'DELETE', `${me}/session`, { expect: 204 });
  for (const type of ['pick_confirmed', 'short_reported']) {
    await stream.waitFor((e) => e.type === type, `${type} of the picker flow`);
  }
}

async function supervisor(c) {
  await c.call('admin', 'POST', '/v1/robots/0/pause', { expect: 200 });
  await c.call('admin', 'POST', '/v1/robots/0/pause', { expect: 200, note: 'paused already' });
  await c.call('viewer', 'GET', '/v1/robots/0', { expect: 200 });
  await c.call('viewer', 'POST', '/v1/robots/0/resume', { expect: 403 });
  await c.call('admin', 'POST', '/v1/robots/0/resume', { expect: 200 });
  await c.call('admin', 'POST', '/v1/robots/9999/pause', { expect: 404 });
  await c.call('admin', 'POST', '/v1/robots/9999/resume', { expect: 404 });
  await c.call('admin', 'PUT', '/v1/pickers/1/zone', { body: { zone: null }, expect: 200 });
  await c.call('admin', 'PUT', '/v1/pickers/1/zone', { body: { zone: 999 }, expect: 400 });
  await c.call('admin', 'PUT', '/v1/pickers/9999/zone', { body: { zone: null }, expect: 404 });
  await c.call('wms', 'PUT', '/v1/pickers/1/zone', { body: { zone: null }, expect: 403 });
  await c.call('admin', 'PATCH', '/v1/settings/dwell', { body: { max_dwell_ms: 5 }, expect: 400 });
  await c.call('admin', 'PATCH', '/v1/settings/dwell', { body: { rule: 'no-such-rule' }, expect: 400 });
  await c.call('wms', 'PATCH', '/v1/settings/dwell', { body: { max_dwell_ms: 30000 }, expect: 403 });
  await c.call('admin', 'PATCH', '/v1/settings/dwell', { body: { rule: 'picker_robot_ratio', skipping_enabled: true }, expect: 200 });
}

// Nobody picks an order of two stops and the maximum dwell is 1 s of site
// time: its robot skips the first stop (the last item is never skipped).
async function forcedSkip(c, stream) {
  const from = stream.events.length;
  await c.call('admin', 'PATCH', '/v1/settings/dwell', { body: { max_dwell_ms: 1000 }, expect: 200 });
  await c.call('wms', 'POST', '/v1/orders', { body: order('SK-1', [['SKU000370', 1], ['SKU000149', 1], ['SKU000329', 1]]), headers: { 'Idempotency-Key': 'sk-1' }, expect: 201 });
  await stream.waitFor((e) => e.type === 'skip', 'a skip of SK-1', from);
}

// At most STREAMS streams at once (serve --event-streams): with them open,
// one more is 503.
const STREAMS = 8;
async function streamLimit(c, open) {
  const extra = [];
  for (let i = open; i < STREAMS; ++i) extra.push(openEvents(c, 'viewer', '?types=fleet'));
  // Each holds its slot once its first event came.
  await Promise.all(extra.map((s, i) => s.waitFor(() => true, `extra stream ${i}`)));
  await c.call('viewer', 'GET', '/v1/events', { expect: 503, note: 'every stream slot taken' });
  await Promise.all(extra.map((s) => s.stop()));
}

// ------------------------------------------------------------------- main --

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const watchdog = setTimeout(() => {
    console.log(`openapi_contract: FAILED: not done within ${WATCHDOG} ms`);
    for (const f of failures) console.log(`  - ${f}`);
    process.exit(1);
  }, WATCHDOG);
  let server;
  let stream;
  try {
    server = await startServer(args.fleetpick, ['--orders', 'api', '--pickers', 'people', '--speed', '50',
      '--max-body', String(MAX_BODY), '--event-streams', String(STREAMS), '--http-threads', '24',
      '--set', 'robots.count=6', '--set', 'pickers.count=3',
      '--set', 'policy.max_dwell=20m']);
    log(`server at ${server.url}`);
    const served = await (await fetch(`${server.url}/v1/openapi.yaml`, { signal: AbortSignal.timeout(LONG) })).text();
    const text = args.document ? readFileSync(args.document, 'utf8') : served;
    log(`document: ${args.document ?? 'as served at /v1/openapi.yaml'}`);
    const doc = yaml.load(text, { schema: yaml.CORE_SCHEMA });
    const c = new Contract(server, compileDocument(doc));

    stream = openEvents(c, 'viewer');
    const { first } = await session(c);
    await stream.waitFor((e) => e.type === 'snapshot', 'a snapshot');
    await stream.waitFor((e) => e.type === 'fleet', 'a fleet event');
    await stream.waitFor((e) => e.type === 'order_state' && e.body.external_id === 'SO-1', 'order_state of SO-1');
    await stream.waitFor((e) => e.type === 'assignment' && e.body.orders.includes(first?.order_id), 'the assignment of SO-1');
    await stream.waitFor((e) => e.type === 'robot_state', 'a robot_state');
    await supervisor(c);
    await pickerFlow(c, stream, first?.order_id);
    await forcedSkip(c, stream);
    await streamLimit(c, 1);
    await c.call('viewer', 'GET', '/v1/kpis', { expect: 200 });
    await c.call('viewer', 'GET', '/v1/robots', { expect: 200 });
    await c.call('viewer', 'GET', '/v1/pickers', { expect: 200 });
    await c.call('viewer', 'GET', '/v1/visits?limit=1000', { expect: 200 });
    await stream.stop();
    stream = null;
    await stopServer(server);
    server = null;

    // B. The default twin (simulated pickers, the scenario's demo orders):
    // what only it shows (pickers walking and picking with exact
    // positions, pickers_mode sim, visits served by a picker).
    server = await startServer(args.fleetpick, ['--speed', '20', '--set', 'robots.count=6', '--set', 'pickers.count=4', '--set', 'induction.staff=1']);
    c.server = server;
    log(`server B (simulated pickers, demo orders) at ${server.url}`);
    stream = openEvents(c, 'viewer');
    await c.call('viewer', 'GET', '/v1/site', { expect: 200 });
    for (const state of ['walking', 'picking', 'at_station']) {
      await c.poll('viewer', '/v1/pickers', (b) => b.pickers.some((p) => p.state === state && p.position), `a picker ${state}`);
    }
    // Simulated pickers' zones are the scenario's: a conflict, declared.
    await c.call('admin', 'PUT', '/v1/pickers/0/zone', { body: { zone: null }, expect: 409 });
    await c.poll('viewer', '/v1/visits', (b) => b.visits.some((v) => v.outcome === 'picked' && v.picker_id !== null), 'a visit served by a picker');
    await stream.waitFor((e) => e.type === 'dispatch', 'a dispatch of a simulated picker');
    await stream.waitFor((e) => e.type === 'order_state' && e.body.to === 'packed', 'a demo order packed');
    for (const path of ['/v1/robots', '/v1/robots/1', '/v1/pickers/1', '/v1/kpis', '/v1/orders?limit=20', '/v1/orders?state=packed', '/v1/visits?robot=1']) {
      await c.call('viewer', 'GET', path, { expect: 200 });
    }
    await stream.stop();
    stream = null;

    // Coverage: every operation called, and answered a success status.
    log('operations (status: times):');
    for (const op of c.operations) {
      const seen = [...op.seen.entries()].sort((a, b) => a[0] - b[0]);
      const declared = Object.keys(op.responses);
      const missing = declared.filter((s) => !op.seen.has(Number(s)));
      console.log(`  ${op.id.padEnd(22)} ${op.method.padEnd(6)} ${op.template.padEnd(32)} ${seen.map(([s, n]) => `${s}:${n}`).join(' ')}${missing.length ? `   (not seen: ${missing.join(' ')})` : ''}`);
      check(seen.length > 0, `${op.id} (${op.method} ${op.template}) was never called: add it to the test's session`);
      check(seen.some(([s]) => s < 400), `${op.id} (${op.method} ${op.template}) never answered a success status`);
    }
    log(`events: ${Object.entries(c.events).map(([type, e]) => `${type}:${e.count}`).join(' ')}`);
    for (const type of ['snapshot', 'fleet', 'order_state', 'assignment', 'robot_state', 'pick_confirmed', 'short_reported', 'skip']) {
      check(c.events[type]?.count > 0, `no ${type} event was checked`);
    }
    const responses = c.operations.reduce((n, op) => n + [...op.seen.values()].reduce((a, b) => a + b, 0), 0);
    log(`${responses} responses, ${c.validated} JSON bodies and events validated`);
  } catch (e) {
    fail(`aborted: ${e.stack ?? e}`);
  } finally {
    if (stream) await stream.stop();
    await stopServer(server);
    clearTimeout(watchdog);
  }
  if (failures.length) {
    console.log(`openapi_contract: FAILED, ${failures.length} problem(s):`);
    for (const f of failures) console.log(`  - ${f}`);
    if (server) console.log(`server stderr (tail):\n${server.stderr().slice(-3000)}`);
    process.exit(1);
  }
  log('OK: every response matched the document');
}

await main();
