// `fleetpick serve` as a child process for the Node tests (live_ui_test,
// openapi_contract_test): on a port the OS picks, with a state folder of its
// own, the given tokens (FLEETPICK_TOKENS) and arguments.
//
//   const server = await startServe(bin, args, { tokens, prefix, timeoutMs, name });
//   server.url, server.child, server.state, server.stderr()
//   await stopServe(server);  // SIGTERM (SIGKILL after 15 s), then the folder goes
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

// Resolves once the server prints its "listening on" line; rejects if it
// exits first or does not print it within timeoutMs. `name` prefixes the
// errors.
export function startServe(bin, args, { tokens, prefix, timeoutMs, name = '' }) {
  const state = mkdtempSync(join(tmpdir(), prefix));
  const env = { ...process.env, FLEETPICK_TOKENS: tokens };
  const child = spawn(bin, ['serve', '--port', '0', '--state-dir', state, ...args], { env, stdio: ['ignore', 'pipe', 'pipe'] });
  const who = name ? `${name}: ` : '';
  let stderr = '';
  child.stderr.on('data', (d) => { stderr = (stderr + d.toString()).slice(-20000); });
  return new Promise((res, rej) => {
    let out = '';
    const timer = setTimeout(() => rej(new Error(`${who}no "listening on" line within ${timeoutMs} ms; stderr: ${stderr.slice(-2000)}`)), timeoutMs);
    child.stdout.on('data', (d) => {
      out += d.toString();
      const m = out.match(/listening on (http:\/\/127\.0\.0\.1:(\d+))\r?\n/);
      if (m) {
        clearTimeout(timer);
        res({ url: m[1], child, state, stderr: () => stderr });
      }
    });
    child.on('exit', (code) => {
      clearTimeout(timer);
      rej(new Error(`${who}fleetpick serve exited (${code}) before listening; stderr: ${stderr.slice(-2000)}`));
    });
  });
}

export async function stopServe(server) {
  if (!server) return;
  if (server.child.exitCode === null) {
    const exited = new Promise((r) => server.child.once('exit', r));
    server.child.kill('SIGTERM');
    const timer = setTimeout(() => server.child.kill('SIGKILL'), 15000);
    await exited;
    clearTimeout(timer);
  }
  rmSync(server.state, { recursive: true, force: true });
}
