// The server with the SGBM matcher, watched: OpenCV's pool is used by the matcher while the
// capture thread rectifies the next frame. Changing OpenCV's process-wide thread count around
// every SGBM frame once crashed its TBB backend here within seconds (SIGSEGV in the capture
// thread's colour conversion); the server must keep streaming and exit cleanly.

import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

import { startServer } from './server.mjs';
import { readMjpegParts } from './http_client.mjs';

const configDir = fileURLToPath(new URL('../../config/', import.meta.url));
let server;
let workDir;

before(async () => {
  const config = JSON.parse(readFileSync(path.join(configDir, 'synthetic-dive.json'), 'utf8'));
  config.arm = path.join(configDir, config.arm);
  config.matcher.type = 'sgbm';
  workDir = mkdtempSync(path.join(tmpdir(), 'rovdepth-sgbm-'));
  const configPath = path.join(workDir, 'sgbm-dive.json');
  writeFileSync(configPath, JSON.stringify(config));
  server = await startServer({ extraArgs: ['--config', configPath] });
});
after(async () => {
  await server?.stop();  // asserts exit code 0 and no signal
  if (workDir) rmSync(workDir, { recursive: true, force: true });
});

describe('SGBM pipeline', () => {
  it('streams 40 overlay frames while capture and matching run in parallel', async () => {
    const { parts } = await readMjpegParts(server.host, server.port, '/stream/overlay.mjpg', 40,
                                           { timeoutMs: 90000 });
    assert.equal(parts.length, 40);
    const status = await (await fetch(`${server.baseUrl}/api/v1/status`)).json();
    assert.equal(status.matcher, 'sgbm');
    assert.ok(status.fps > 0, `fps ${status.fps}`);
  });
});
