// Starts the real rovdepth binary (env ROVDEPTH_BIN) on 127.0.0.1, port 0, for one test file,
// and stops it with SIGTERM, insisting on a clean exit within a second.

import { spawn } from 'node:child_process';
import assert from 'node:assert/strict';

const START_TIMEOUT_MS = 30_000;
// A stop waits for the frame being matched (SGBM at 1280x960: ~0.2 s alone, several times that
// while the two cores are shared with a parallel test) before the threads are joined.
const STOP_TIMEOUT_MS = 2_500;

// Resolves to { baseUrl, host, port, pid, stop, kill, output, fd3 } once the server printed its
// URL line. `env` is added to this process's environment (tokens, say); `config` replaces
// ROVDEPTH_CONFIG; `fd3`: the child gets a stream socket as descriptor 3 (a CAN bus as "fd:3"),
// whose writable end this process holds.
export async function startServer({ extraArgs = [], env = {}, config, fd3 = false } = {}) {
  const binary = process.env.ROVDEPTH_BIN;
  assert.ok(binary, 'ROVDEPTH_BIN must name the rovdepth binary');
  const args = ['--port', '0', '--bind', '127.0.0.1', ...extraArgs];
  const configPath = config ?? process.env.ROVDEPTH_CONFIG;
  if (configPath) args.push('--config', configPath);
  const stdio = fd3 ? ['ignore', 'pipe', 'pipe', 'pipe'] : ['ignore', 'pipe', 'pipe'];
  const child = spawn(binary, args, { stdio, env: { ...process.env, ...env } });
  const output = { stdout: '', stderr: '' };
  child.stderr.on('data', (chunk) => { output.stderr += chunk; });

  const exited = new Promise((resolve) => {
    child.on('exit', (code, signal) => resolve({ code, signal }));
  });
  const url = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(
        `no http://HOST:PORT/ line within ${START_TIMEOUT_MS} ms\n${output.stderr}`)),
        START_TIMEOUT_MS);
    child.stdout.on('data', (chunk) => {
      output.stdout += chunk;
      const match = output.stdout.match(/http:\/\/([0-9.]+|\[[0-9a-f:]+\]|[a-z0-9.-]+):(\d+)\//i);
      if (match) {
        clearTimeout(timer);
        resolve({ host: match[1], port: Number(match[2]) });
      }
    });
    child.on('exit', (code, signal) => {
      clearTimeout(timer);
      reject(new Error(`rovdepth exited (code ${code}, signal ${signal}) before listening\n` +
                       output.stderr));
    });
    child.on('error', (error) => { clearTimeout(timer); reject(error); });
  });

  async function stop() {
    child.kill('SIGTERM');
    const timeout = new Promise((resolve) =>
      setTimeout(() => resolve('timeout'), STOP_TIMEOUT_MS));
    const result = await Promise.race([exited, timeout]);
    if (result === 'timeout') {
      child.kill('SIGKILL');
      await exited;
      assert.fail(`rovdepth did not exit within ${STOP_TIMEOUT_MS} ms of SIGTERM`);
    }
    assert.equal(result.signal, null, `rovdepth died of ${result.signal}\n${output.stderr}`);
    assert.equal(result.code, 0, `rovdepth exited with ${result.code}\n${output.stderr}`);
  }

  // SIGKILL, as a power cut would: no clean-up runs. Resolves once the process is gone.
  async function kill() {
    child.kill('SIGKILL');
    await exited;
  }

  return {
    ...url, baseUrl: `http://${url.host}:${url.port}`, pid: child.pid, stop, kill, output,
    fd3: fd3 ? child.stdio[3] : null,
  };
}
