// Issue 10: an accepted PATCH of a live parameter reaches every telemetry client as a "params"
// message within 100 ms of the answer (the dashboards refetch the parameters on it), also the
// new /nearest_surface/alarm_distance_mm. Prints the delays it measured.

import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import WebSocket from 'ws';
import { percentile } from './http_client.mjs';
import { startServer } from './server.mjs';

const PILOT = 'pilot-token-for-the-broadcast-test-0123';
const CLIENTS = 5;
const PATCHES = 20;
const LIMIT_MS = 100;

describe('params messages after an accepted PATCH', () => {
  let server, stateDir;
  const sockets = [];
  before(async () => {
    stateDir = mkdtempSync(path.join(tmpdir(), 'rovdepth-broadcast-'));
    server = await startServer({ extraArgs: ['--state-dir', stateDir],
                                 env: { ROVDEPTH_PILOT_TOKEN: PILOT } });
  });
  after(async () => {
    for (const socket of sockets) socket.close();
    await server?.stop();
    rmSync(stateDir, { recursive: true, force: true });
  });

  it(`reach all ${CLIENTS} telemetry clients within ${LIMIT_MS} ms`, async () => {
    // Each client: every params message with its arrival time.
    const arrivals = [];
    for (let i = 0; i < CLIENTS; ++i) {
      const seen = [];
      const socket = new WebSocket(`ws://${server.host}:${server.port}/ws/v1/telemetry`);
      socket.on('message', (data) => {
        const message = JSON.parse(data.toString());
        if (message.type === 'params') seen.push({ at: performance.now(), message });
      });
      await new Promise((resolve, reject) => { socket.on('open', resolve); socket.on('error', reject); });
      sockets.push(socket);
      arrivals.push(seen);
    }
    const afterAnswerMs = [], afterRequestMs = [];
    for (let i = 0; i < PATCHES; ++i) {
      const alarm = 40 + i;  // a different value each time: every PATCH is a change
      const started = performance.now();
      const response = await fetch(`${server.baseUrl}/api/v1/params`, {
        method: 'PATCH',
        headers: { authorization: `Bearer ${PILOT}`, 'content-type': 'application/merge-patch+json' },
        body: JSON.stringify({ nearest_surface: { alarm_distance_mm: alarm } }),
      });
      const answered = performance.now();
      const body = await response.json();
      assert.equal(response.status, 200, JSON.stringify(body));
      assert.deepEqual(body.changed, ['/nearest_surface/alarm_distance_mm']);
      assert.equal(body.params.nearest_surface.alarm_distance_mm, alarm);
      const announces = (a) => a.message.params?.nearest_surface?.alarm_distance_mm === alarm;
      const deadline = performance.now() + 2000;
      while (!arrivals.every((seen) => seen.some(announces)) && performance.now() < deadline)
        await new Promise((r) => setTimeout(r, 2));
      for (const [client, seen] of arrivals.entries()) {
        const arrival = seen.find(announces);
        assert.ok(arrival, `client ${client}: no params message for alarm ${alarm}`);
        assert.deepEqual(arrival.message.changed, ['/nearest_surface/alarm_distance_mm']);
        afterAnswerMs.push(Math.max(0, arrival.at - answered));
        afterRequestMs.push(arrival.at - started);
      }
    }
    const figures = (values) => `p50 ${percentile(values, 50).toFixed(1)} ms, ` +
        `p95 ${percentile(values, 95).toFixed(1)} ms, max ${Math.max(...values).toFixed(1)} ms`;
    console.log(`# params message after the PATCH answer (${CLIENTS} clients x ${PATCHES} patches): ` +
                figures(afterAnswerMs));
    console.log(`# params message after the PATCH request: ${figures(afterRequestMs)}`);
    assert.ok(percentile(afterRequestMs, 95) < LIMIT_MS,
              `p95 ${percentile(afterRequestMs, 95).toFixed(1)} ms from the request`);
  });
});
