// Validates VDA 5050 messages against the official JSON schemas (draft
// 2020-12, third_party/vda5050/<version>/) with ajv from web/node_modules.
//
//   node validate.mjs [--schemas DIR] < messages.jsonl
//
// Each input line is {"topic": "uagv/v2/M/S/state", "payload": <object or
// the payload text>}; the topic's last level picks the schema. Prints one
// line per violation ("violation: TOPIC: /path: message"), then
// "validated N messages, M violations" and exits 1 if M > 0 (or on a line
// that is not such an object: a broken harness must not pass).
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const webDir = process.env.FLEETPICK_WEB_DIR ?? resolve(here, '../../web');
const require = createRequire(join(webDir, 'package.json'));
const Ajv2020 = require('ajv/dist/2020').default;
const addFormats = require('ajv-formats').default ?? require('ajv-formats');

const args = process.argv.slice(2);
let schemaDir = resolve(here, '../../third_party/vda5050/2.1.0');
for (let i = 0; i < args.length; ++i) {
  if (args[i] === '--schemas') schemaDir = resolve(args[++i]);
}

// strict: false, since the official schemas carry a non-standard
// "subtopic" keyword.
const ajv = new Ajv2020({ strict: false, allErrors: true });
addFormats(ajv);
const kinds = ['order', 'instantActions', 'state', 'visualization', 'connection', 'factsheet'];
const validators = {};
for (const kind of kinds) {
  validators[kind] = ajv.compile(JSON.parse(readFileSync(join(schemaDir, `${kind}.schema`), 'utf8')));
}

const input = readFileSync(0, 'utf8');
let count = 0;
let violations = 0;
let lineNo = 0;
for (const line of input.split('\n')) {
  ++lineNo;
  if (line.trim() === '') continue;
  let msg;
  try {
    msg = JSON.parse(line);
  } catch (e) {
    console.log(`bad input line ${lineNo}: not JSON (${e.message})`);
    process.exit(2);
  }
  const kind = String(msg.topic ?? '').split('/').pop();
  const validate = validators[kind];
  if (!validate) {
    console.log(`bad input line ${lineNo}: topic '${msg.topic}' names no schema`);
    process.exit(2);
  }
  let payload = msg.payload;
  if (typeof payload === 'string') {
    try {
      payload = JSON.parse(payload);
    } catch (e) {
      ++count;
      ++violations;
      console.log(`violation: ${msg.topic}: payload is not JSON`);
      continue;
    }
  }
  ++count;
  if (!validate(payload)) {
    for (const err of validate.errors) {
      ++violations;
      console.log(`violation: ${msg.topic}: ${err.instancePath || '/'}: ${err.message} ${JSON.stringify(err.params)}`);
    }
  }
}
console.log(`validated ${count} messages, ${violations} violations`);
process.exit(violations > 0 ? 1 : 0);
