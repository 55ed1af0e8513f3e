// Live control (issue 8 §5) against the real rovdepth binary with real clients (Node's fetch and
// `ws`): a PATCH shows in the status and the telemetry from applies_from_frame on, ELAS <-> SGBM
// swapped under a streaming viewer, every refusal of a bad input, persistence across kill -9,
// presets and history, the auth matrix of a closed-reads server, the memory of a server with
// slow cloud subscribers and the Python sweep example. Every HTTP answer is checked against
// shared/openapi.json. Prints the figures of the issue: PATCH round trip p50/p95, frames until a
// change shows, RSS with 20 cloud subscribers of which 5 never read.
//
// Three servers: the full-size dive with open reads (A), and a 320x240 copy of the dive that
// starts in under a second, for the kill -9 cycles (B, restarted on one state dir) and with
// closed reads (C).

import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import http from 'node:http';
import { mkdtempSync, readFileSync, readdirSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import WebSocket from 'ws';
import Ajv2020 from 'ajv/dist/2020.js';

import { startServer } from './server.mjs';
import { percentile, smallDive } from './http_client.mjs';
import { responseValidator } from './openapi_check.mjs';

const PILOT = 'pilot-token-for-live-control-tests-0123456789';
const OBSERVER = 'observer-token-for-live-control-tests-0123456789';
const TOKENS = { ROVDEPTH_PILOT_TOKEN: PILOT, ROVDEPTH_OBSERVER_TOKEN: OBSERVER };
const HERE = path.dirname(fileURLToPath(import.meta.url));
const DIVE_CONFIG = path.resolve(HERE, '../../config/synthetic-dive.json');
const MERGE_PATCH = 'application/merge-patch+json';

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
let validate;
let validateTelemetry;

before(async () => {
  validate = await responseValidator();
  const ajv = new Ajv2020({ strict: false, allErrors: true });
  const schema = JSON.parse(readFileSync(path.resolve(HERE, '../../shared/telemetry.schema.json'),
                                         'utf8'));
  ajv.addSchema(schema);
  validateTelemetry = (message) => {
    const check = ajv.getSchema(`rovdepth/telemetry.schema.json#/$defs/${message.type}`);
    assert.ok(check, `telemetry message of unknown type ${message.type}`);
    assert.ok(check(message), `${JSON.stringify(check.errors)} in ${JSON.stringify(message).slice(0, 300)}`);
  };
});

// A copy of the dive's config in `dir` (its arm path made absolute), edited by `edit`.
function writeConfig(dir, edit) {
  const config = JSON.parse(readFileSync(DIVE_CONFIG, 'utf8'));
  config.arm = path.resolve(path.dirname(DIVE_CONFIG), config.arm);
  edit(config);
  const file = path.join(dir, 'config.json');
  writeFileSync(file, JSON.stringify(config, null, 1));
  return file;
}

// HTTP against `server()` with every answer checked against the OpenAPI document. Resolves
// { status, headers, body } (body: parsed JSON, else text).
function client(server) {
  // `mismatches`: an array that collects a disagreement with the document instead of failing at
  // once (the test asserts it empty at its end, after checking the rest).
  return async function call(method, route, { token = PILOT, body, contentType, template,
                                               headers = {}, mismatches } = {}) {
    const sent = { ...headers };
    if (token) sent.authorization = `Bearer ${token}`;
    if (contentType) sent['content-type'] = contentType;
    else if (body !== undefined) sent['content-type'] = 'application/json';
    const response = await fetch(`${server().baseUrl}${route}`, {
      method, headers: sent,
      body: body === undefined ? undefined : (typeof body === 'string' ? body : JSON.stringify(body)),
    });
    const type = response.headers.get('content-type') ?? '';
    const isJson = /json/.test(type);
    const raw = Buffer.from(await response.arrayBuffer());
    const parsed = isJson && raw.length ? JSON.parse(raw.toString()) : (isJson ? '' : raw);
    const check = validate({ method, route: template ?? route, status: response.status,
                             contentType: type, body: parsed });
    const mismatch = `${method} ${route} ${response.status}: ${check.errors.join('; ')}\n` +
                     `${JSON.stringify(parsed).slice(0, 400)}`;
    if (mismatches && !check.valid) mismatches.push(mismatch);
    else assert.ok(check.valid, mismatch);
    return { status: response.status, headers: response.headers, body: parsed };
  };
}

// Resolves the first status whose frame is `sequence` or newer.
async function statusFrom(call, sequence, timeoutMs = 30000) {
  const deadline = Date.now() + timeoutMs;
  for (;;) {
    const { body } = await call('GET', '/api/v1/status');
    if ((body.frame?.sequence ?? -1) >= sequence) return body;
    if (Date.now() > deadline) assert.fail(`no frame ${sequence} within ${timeoutMs} ms`);
    await sleep(30);
  }
}

function openSocket(url, { headers } = {}) {
  const socket = new WebSocket(url, { headers });
  return new Promise((resolve, reject) => {
    socket.on('open', () => resolve(socket));
    socket.on('unexpected-response', (request, response) => {
      const chunks = [];
      response.on('data', (chunk) => chunks.push(chunk));
      response.on('end', () => {
        const error = new Error(`upgrade refused: ${response.statusCode}`);
        error.status = response.statusCode;
        error.contentType = response.headers['content-type'];
        error.body = Buffer.concat(chunks).toString();
        reject(error);
      });
    });
    socket.on('error', reject);
  });
}

// An MJPEG viewer that keeps reading until stop(): part arrival times and whether it dropped.
function mjpegViewer(host, port, route) {
  const viewer = { partTimesMs: [], status: null, dropped: null, sequences: [] };
  let buffer = Buffer.alloc(0);
  let stopping = false;
  const request = http.get({ host, port, path: route, agent: false }, (response) => {
    viewer.status = response.statusCode;
    const boundary = /boundary=([^;]+)/.exec(response.headers['content-type'] ?? '')?.[1];
    const delimiter = Buffer.from(`--${boundary}\r\n`);
    response.on('data', (chunk) => {
      buffer = Buffer.concat([buffer, chunk]);
      for (;;) {
        const start = buffer.indexOf(delimiter);
        const headerEnd = start < 0 ? -1 : buffer.indexOf('\r\n\r\n', start);
        if (headerEnd < 0) break;
        const headerText = buffer.subarray(start + delimiter.length, headerEnd).toString('latin1');
        const length = Number(/content-length:\s*(\d+)/i.exec(headerText)?.[1]);
        if (!Number.isInteger(length) || buffer.length < headerEnd + 4 + length) break;
        viewer.partTimesMs.push(performance.now());
        viewer.sequences.push(Number(/x-frame-sequence:\s*(\d+)/i.exec(headerText)?.[1]));
        buffer = buffer.subarray(headerEnd + 4 + length);
      }
    });
    response.on('close', () => { if (!stopping) viewer.dropped = 'response closed'; });
  });
  request.on('error', (error) => { if (!stopping) viewer.dropped = error.message; });
  viewer.stop = () => { stopping = true; request.destroy(); };
  return viewer;
}

function residentSetKiB(pid) {
  const match = /VmRSS:\s+(\d+) kB/.exec(readFileSync(`/proc/${pid}/status`, 'utf8'));
  return Number(match[1]);
}

describe('server A: the full-size dive, reads open on loopback', () => {
  let server;
  let stateDir;
  const call = client(() => server);
  const patch = (body, options = {}) =>
    call('PATCH', '/api/v1/params', { body, contentType: MERGE_PATCH, ...options });

  before(async () => {
    stateDir = mkdtempSync(path.join(tmpdir(), 'rovdepth-live-a-'));
    server = await startServer({ extraArgs: ['--state-dir', stateDir], env: TOKENS,
                                 config: DIVE_CONFIG });
  });
  after(async () => {
    if (server) await server.stop();
    rmSync(stateDir, { recursive: true, force: true });
  });

  it('a PATCH shows in the status and the telemetry from applies_from_frame on', async () => {
    const frames = [];  // { sequence, settings_revision }
    const events = [];
    const telemetry = await openSocket(`ws://${server.host}:${server.port}/ws/v1/telemetry`);
    telemetry.on('message', (data) => {
      const message = JSON.parse(data.toString());
      validateTelemetry(message);
      if (message.type === 'frame') frames.push(message);
      if (message.type === 'params') events.push(message);
    });
    try {
      const deadline = Date.now() + 20000;
      while (frames.length < 2 && Date.now() < deadline) await sleep(50);
      assert.ok(frames.length >= 2, 'no telemetry frames');
      const roundTripsMs = [];
      const framesUntilShown = [];
      for (let i = 0; i < 20; i++) {
        const alpha = Number((0.3 + 0.02 * i).toFixed(2));
        const newestAtPatch = frames.at(-1).sequence;
        const started = performance.now();
        const { status, body } = await patch({ overlay: { alpha } });
        roundTripsMs.push(performance.now() - started);
        assert.equal(status, 200, JSON.stringify(body));
        assert.equal(body.params.overlay.alpha, alpha);
        assert.deepEqual(body.changed, ['/overlay/alpha']);
        assert.deepEqual(body.restart_required, []);
        assert.ok(Number.isInteger(body.applies_from_frame) && body.applies_from_frame > newestAtPatch,
                  `applies_from_frame ${body.applies_from_frame}, newest frame ${newestAtPatch}`);
        const shown = await statusFrom(call, body.applies_from_frame);
        assert.equal(shown.overlay.alpha, alpha);
        assert.equal(shown.settings.applies_from_frame, body.applies_from_frame);
        const revision = shown.settings.applied_revision;
        assert.equal(shown.settings.revision, revision, 'the newest frame has the newest settings');
        // The telemetry: the event with the changed path, and each frame's settings revision.
        const until = Date.now() + 10000;
        while ((!events.some((e) => e.applies_from_frame === body.applies_from_frame) ||
                !frames.some((f) => f.sequence >= body.applies_from_frame)) && Date.now() < until)
          await sleep(20);
        const event = events.find((e) => e.applies_from_frame === body.applies_from_frame);
        assert.ok(event, `no params event for frame ${body.applies_from_frame}`);
        assert.deepEqual(event.changed, ['/overlay/alpha']);
        assert.equal(event.params.overlay.alpha, alpha);
        for (const frame of frames.filter((f) => f.sequence > newestAtPatch)) {
          if (frame.sequence >= body.applies_from_frame)
            assert.ok(frame.settings_revision >= revision, `frame ${frame.sequence}: revision ` +
                      `${frame.settings_revision}, expected ${revision} from ${body.applies_from_frame}`);
          else
            assert.ok(frame.settings_revision < revision, `frame ${frame.sequence} before ` +
                      `${body.applies_from_frame} already has revision ${frame.settings_revision}`);
        }
        const first = frames.find((f) => f.settings_revision >= revision);
        assert.ok(first, `no telemetry frame with revision ${revision}`);
        framesUntilShown.push(first.sequence - newestAtPatch);
      }
      console.log(`# PATCH round trip over ${roundTripsMs.length} patches: ` +
                  `p50 ${percentile(roundTripsMs, 50).toFixed(1)} ms, ` +
                  `p95 ${percentile(roundTripsMs, 95).toFixed(1)} ms`);
      console.log(`# frames (sequence numbers) from the newest at the PATCH to the first that ` +
                  `shows it: p50 ${percentile(framesUntilShown, 50)}, ` +
                  `max ${Math.max(...framesUntilShown)}`);
    } finally {
      telemetry.close();
    }
  });

  it('every bad input is refused with its envelope and leaves the params unchanged', async () => {
    const before = (await call('GET', '/api/v1/params')).body;
    const cases = [
      { name: 'malformed JSON', body: '{"overlay": {"alpha": 0.5', status: 400, code: 'bad_json' },
      { name: 'wrong content type', body: '{"overlay": {"alpha": 0.5}}', contentType: 'text/plain',
        status: 415, code: 'unsupported_media_type' },
      { name: 'body over 64 KiB', body: JSON.stringify({ name: 'x'.repeat(70 * 1024) }),
        status: 413, code: 'body_too_large' },
      { name: 'unknown key', body: { overlay: { opacity: 0.5 } }, status: 422,
        paths: ['/overlay/opacity'] },
      { name: 'wrong type', body: { overlay: { alpha: 'half' } }, status: 422,
        paths: ['/overlay/alpha'] },
      { name: 'out of range', body: { overlay: { alpha: 1.5 } }, status: 422,
        paths: ['/overlay/alpha'] },
      { name: 'cross-field: min >= max distance', body: { overlay: { min_distance_mm: 2000 } },
        status: 422, paths: ['/overlay/min_distance_mm'] },
      { name: 'read-only calibration', body: { rig: { left: { fx_px: 650 } } }, status: 422,
        paths: ['/rig/left/fx_px'] },
      { name: 'read-only arm', body: { arm: { tool: { d_e_mm: 100 } } }, status: 422,
        paths: ['/arm/tool/d_e_mm'] },
      { name: 'several bad paths at once, one good one', status: 422,
        body: { overlay: { alpha: 0.9, colormap: 'jet', max_distance_mm: -1 },
                matcher: { type: 'census' }, rig: { right: { k1: 0 } }, bogus: true },
        paths: ['/overlay/colormap', '/overlay/max_distance_mm', '/matcher/type',
                '/rig/right/k1', '/bogus'] },
      { name: 'observer', body: { overlay: { alpha: 0.5 } }, token: OBSERVER, status: 403,
        code: 'forbidden' },
      { name: 'no credentials', body: { overlay: { alpha: 0.5 } }, token: null, status: 401,
        code: 'unauthorized' },
    ];
    for (const c of cases) {
      const answer = await call('PATCH', '/api/v1/params', {
        body: c.body, contentType: c.contentType ?? MERGE_PATCH,
        token: c.token === undefined ? PILOT : c.token,
      });
      assert.equal(answer.status, c.status, `${c.name}: ${JSON.stringify(answer.body).slice(0, 300)}`);
      assert.equal(answer.body.error.status, c.status, c.name);
      assert.ok(answer.body.error.message.length > 10, c.name);
      if (c.code) assert.equal(answer.body.error.code, c.code, c.name);
      if (c.paths) {
        const named = answer.body.error.problems.map((p) => p.path);
        for (const pointer of c.paths)
          assert.ok(named.some((p) => p === pointer || p.startsWith(`${pointer}/`) ||
                               pointer.startsWith(`${p}/`)),
                    `${c.name}: ${pointer} not named in ${JSON.stringify(named)}`);
        for (const problem of answer.body.error.problems) assert.ok(problem.expected, c.name);
      }
      if (c.status === 401) assert.match(answer.headers.get('www-authenticate') ?? '', /^Bearer /);
      assert.deepEqual((await call('GET', '/api/v1/params')).body, before,
                       `${c.name}: the params changed`);
    }
    // A bad control message on either socket: an error message back, the socket still open.
    for (const [route, expected] of [['/ws/v1/telemetry', /rate_hz/], ['/ws/v1/cloud', /mode/]]) {
      const socket = await openSocket(`ws://${server.host}:${server.port}${route}`);
      const errors = [];
      socket.on('message', (data, binary) => {
        if (binary) return;
        const message = JSON.parse(data.toString());
        if (message.type === 'error') { validateTelemetry(message); errors.push(message); }
      });
      socket.send('{"rate_hz": ');
      socket.send(JSON.stringify({ rate_hz: -4 }));
      const deadline = Date.now() + 5000;
      while (errors.length < 2 && Date.now() < deadline) await sleep(20);
      assert.equal(errors.length, 2, `${route}: ${JSON.stringify(errors)}`);
      assert.match(errors[0].error.message, /not JSON/);
      assert.match(errors[0].error.message, expected);
      assert.match(errors[1].error.message, /rate_hz = -4: expected a number from/);
      assert.equal(socket.readyState, WebSocket.OPEN);
      socket.close();
    }
  });

  it('the Python sweep example runs against the server and puts the value back', async () => {
    const original = (await call('GET', '/api/v1/params')).body.overlay.alpha;
    const child = spawn('python3', [path.join(HERE, 'sweep_parameter.py'), server.baseUrl,
                                    '/overlay/alpha', '0.3', '0.6'],
                        { env: { ...process.env, ROVDEPTH_PILOT_TOKEN: PILOT } });
    let stdout = '';
    let stderr = '';
    child.stdout.on('data', (chunk) => { stdout += chunk; });
    child.stderr.on('data', (chunk) => { stderr += chunk; });
    const code = await new Promise((resolve) => child.on('exit', resolve));
    console.log(stdout.replace(/^/gm, '# '));
    assert.equal(code, 0, `${stdout}\n${stderr}`);
    const rows = stdout.split('\n').filter((line) => /^\s*0\.[36]\s+\d/.test(line));
    assert.equal(rows.length, 2, stdout);
    assert.match(rows[0], /^\s*0\.3\s/);
    assert.match(rows[1], /^\s*0\.6\s/);
    assert.equal((await call('GET', '/api/v1/params')).body.overlay.alpha, original);
    const history = (await call('GET', '/api/v1/params/history')).body.changes.slice(-3);
    assert.deepEqual(history.map((h) => h.changes[0].new), [0.3, 0.6, original]);
  });

  it('20 cloud subscribers of which 5 never read keep the server memory bounded', async () => {
    const url = `ws://${server.host}:${server.port}/ws/v1/cloud`;
    const before = residentSetKiB(server.pid);
    const sockets = [];
    const counts = [];
    for (let i = 0; i < 20; i++) {
      const socket = await openSocket(url);
      const index = i;
      counts.push(0);
      socket.on('message', (data, binary) => { if (binary) counts[index]++; });
      if (i < 5) socket._socket.pause();
      sockets.push(socket);
    }
    const samples = [];
    try {
      for (let second = 0; second < 15; second++) {
        await sleep(1000);
        samples.push(residentSetKiB(server.pid));
      }
    } finally {
      for (const socket of sockets) socket.terminate();
    }
    await sleep(1500);
    const afterKiB = residentSetKiB(server.pid);
    const mib = (kib) => (kib / 1024).toFixed(0);
    const fast = counts.slice(5);
    console.log(`# RSS with 20 cloud subscribers, 5 never reading: before ${mib(before)} MiB, ` +
                `during ${samples.map(mib).join(' ')} MiB, after ${mib(afterKiB)} MiB`);
    console.log(`# clouds per fast client in 15 s: min ${Math.min(...fast)}, ` +
                `max ${Math.max(...fast)}; slow clients: ${counts.slice(0, 5).join(' ')}`);
    const peak = Math.max(...samples);
    assert.ok(peak - before < 150 * 1024, `RSS grew by ${mib(peak - before)} MiB`);
    // Flattens: the last 5 s grow by less than a tenth of the bound.
    assert.ok(samples.at(-1) - samples[9] < 15 * 1024,
              `RSS still grows: ${mib(samples[9])} -> ${mib(samples.at(-1))} MiB`);
    for (const count of fast) assert.ok(count >= 5, `a fast client got ${count} clouds in 15 s`);
    await call('GET', '/api/v1/status');
  });

  it('ELAS <-> SGBM 20 times under a streaming viewer; then SIGTERM exits 0', async () => {
    const viewer = mjpegViewer(server.host, server.port, '/stream/overlay.mjpg');
    try {
      const start = Date.now();
      while (viewer.partTimesMs.length < 2 && Date.now() - start < 20000) await sleep(50);
      assert.ok(viewer.partTimesMs.length >= 2, `viewer: status ${viewer.status}, no parts`);
      let type = (await call('GET', '/api/v1/params')).body.matcher.type;
      for (let i = 0; i < 20; i++) {
        type = type === 'elas' ? 'sgbm' : 'elas';
        const { status, body } = await patch({ matcher: { type } });
        assert.equal(status, 200, JSON.stringify(body));
        assert.deepEqual(body.changed, ['/matcher/type']);
        const shown = await statusFrom(call, body.applies_from_frame);
        assert.equal(shown.matcher, type, `swap ${i}: frame ${shown.frame.sequence}`);
        assert.equal(viewer.dropped, null, `the viewer dropped at swap ${i}`);
      }
      const partsBefore = viewer.partTimesMs.length;
      await sleep(1000);
      assert.ok(viewer.partTimesMs.length > partsBefore, 'no parts after the last swap');
      const gapsMs = viewer.partTimesMs.slice(1).map((t, k) => t - viewer.partTimesMs[k]);
      console.log(`# viewer during 20 swaps: ${viewer.partTimesMs.length} parts, largest gap ` +
                  `${Math.max(...gapsMs).toFixed(0)} ms`);
      assert.ok(Math.max(...gapsMs) < 3000, `a gap of ${Math.max(...gapsMs).toFixed(0)} ms`);
      assert.equal(viewer.dropped, null);
    } finally {
      viewer.stop();
    }
    const stopping = server;
    server = null;
    await stopping.stop();  // asserts exit code 0 within its timeout
  });
});

describe('server B: a small dive restarted on one state dir', () => {
  let server;
  let stateDir;
  let config;
  const call = client(() => server);
  const patch = (body, options = {}) =>
    call('PATCH', '/api/v1/params', { body, contentType: MERGE_PATCH, ...options });
  const preset = (method, name, options = {}) =>
    call(method, `/api/v1/presets/${name}`, { template: '/api/v1/presets/{name}', ...options });
  const start = async () => {
    server = await startServer({ extraArgs: ['--state-dir', stateDir], env: TOKENS, config });
    const status = await statusFrom(call, 0);
    assert.equal(status.source, 'synthetic dive');
    return server;
  };
  const stateFilesParse = () => {
    const names = readdirSync(stateDir).filter((name) => name.endsWith('.json'));
    assert.ok(names.includes('params.json'), `state files: ${names}`);
    for (const name of names) JSON.parse(readFileSync(path.join(stateDir, name), 'utf8'));
    return names;
  };

  before(async () => {
    stateDir = mkdtempSync(path.join(tmpdir(), 'rovdepth-live-b-'));
    config = writeConfig(stateDir, smallDive);
    await start();
  });
  after(async () => {
    if (server) await server.stop();
    rmSync(stateDir, { recursive: true, force: true });
  });

  it('presets: PUT, GET, list, apply, DELETE; history with role and old -> new; both kept', async () => {
    const name = 'close-work';
    const presetPatch = { overlay: { min_distance_mm: 50, max_distance_mm: 600 } };
    assert.equal((await preset('GET', name)).status, 404);
    const put = await preset('PUT', name, { body: presetPatch });
    assert.equal(put.status, 201, JSON.stringify(put.body));
    const bad = await preset('PUT', 'broken', { body: { overlay: { alpha: 3 } } });
    assert.equal(bad.status, 422);
    assert.equal(bad.body.error.problems[0].path, '/overlay/alpha');
    const got = await preset('GET', name);
    assert.equal(got.status, 200);
    assert.deepEqual(got.body, { name, patch: presetPatch });
    const list = (await call('GET', '/api/v1/presets')).body.presets;
    assert.ok(list.some((p) => p.name === name), JSON.stringify(list));
    assert.ok(!list.some((p) => p.name === 'broken'));

    const applied = await call('POST', `/api/v1/presets/${name}/apply`,
                               { template: '/api/v1/presets/{name}/apply' });
    assert.equal(applied.status, 200, JSON.stringify(applied.body));
    assert.deepEqual([...applied.body.changed].sort(),
                     ['/overlay/max_distance_mm', '/overlay/min_distance_mm']);
    const params = (await call('GET', '/api/v1/params')).body;
    assert.equal(params.overlay.min_distance_mm, 50);
    assert.equal(params.overlay.max_distance_mm, 600);
    const shown = await statusFrom(call, applied.body.applies_from_frame);
    assert.equal(shown.overlay.max_distance_mm, 600);

    const entry = (await call('GET', '/api/v1/params/history')).body.changes.at(-1);
    assert.equal(entry.role, 'pilot');
    const byPath = Object.fromEntries(entry.changes.map((c) => [c.path, c]));
    assert.deepEqual(byPath['/overlay/min_distance_mm'], { path: '/overlay/min_distance_mm', old: 100, new: 50 });
    assert.deepEqual(byPath['/overlay/max_distance_mm'], { path: '/overlay/max_distance_mm', old: 1500, new: 600 });

    await preset('PUT', 'to-delete', { body: { overlay: { alpha: 0.2 } } });
    const deleted = await preset('DELETE', 'to-delete');
    assert.equal(deleted.status, 204);
    assert.equal((await preset('DELETE', 'to-delete')).status, 404);

    const historyBefore = (await call('GET', '/api/v1/params/history')).body;
    await server.stop();
    await start();
    assert.deepEqual((await preset('GET', name)).body,
                     { name, patch: presetPatch });
    assert.equal((await preset('GET', 'to-delete')).status, 404);
    assert.deepEqual((await call('GET', '/api/v1/params/history')).body, historyBefore);
    assert.equal((await call('GET', '/api/v1/params')).body.overlay.max_distance_mm, 600);
    assert.equal((await statusFrom(call, 0)).overlay.max_distance_mm, 600);
  });

  it('a restart parameter is accepted with restart_required and not applied live', async () => {
    const port = server.port;
    const mismatches = [];
    const answer = await patch({ server: { port: 9000 } }, { mismatches });
    assert.equal(answer.status, 200, JSON.stringify(answer.body));
    assert.deepEqual(answer.body.restart_required, ['/server/port']);
    assert.equal(answer.body.applies_from_frame, null);
    assert.equal(answer.body.params.server.port, 9000);
    // Still served where it was, and the next answer still says a restart is pending.
    const next = await patch({ overlay: { alpha: 0.45 } });
    assert.equal(next.status, 200);
    assert.deepEqual(next.body.restart_required, ['/server/port']);
    assert.equal(server.port, port);
    assert.equal((await statusFrom(call, next.body.applies_from_frame)).overlay.alpha, 0.45);
    assert.deepEqual(mismatches, [], 'answers that disagree with shared/openapi.json');
  });

  it('kill -9 at random moments while patching: a restart serves a value that was sent', async () => {
    // Values walk round 150..499, below this config's max_distance_mm (600), so that a fast
    // machine's many patches never reach the range's other end; consecutive ones always differ.
    let sent = 0;
    const nextValue = () => 150 + (++sent % 350);
    for (let cycle = 0; cycle < 6; cycle++) {
      let acknowledged = (await call('GET', '/api/v1/params')).body.overlay.min_distance_mm;
      let inFlight = acknowledged;
      let killed = false;
      const patching = (async () => {
        while (!killed) {
          inFlight = nextValue();
          try {
            const answer = await patch({ overlay: { min_distance_mm: inFlight } });
            assert.equal(answer.status, 200, JSON.stringify(answer.body));
            acknowledged = inFlight;
          } catch (error) {
            if (!killed) throw error;
          }
        }
      })();
      await sleep(100 + Math.random() * 600);
      killed = true;
      await server.kill();
      await patching;
      const candidates = [acknowledged, inFlight];
      stateFilesParse();
      await start();
      const restored = (await call('GET', '/api/v1/params')).body.overlay.min_distance_mm;
      assert.ok(candidates.includes(restored),
                `cycle ${cycle}: restored ${restored}, sent ${candidates.join(' or ')}`);
      assert.doesNotMatch(server.output.stderr, / E /, server.output.stderr);
      console.log(`# kill -9 cycle ${cycle}: acknowledged ${acknowledged}, in flight ${inFlight}, ` +
                  `restored ${restored}`);
    }
  });

  it('a corrupt state file is named, moved aside and the config values served', async () => {
    await server.stop();
    server = null;
    writeFileSync(path.join(stateDir, 'params.json'), '{"format": 1, "patch": {"overlay": ');
    await start();
    assert.match(server.output.stderr, /params\.json/);
    const moved = readdirSync(stateDir).filter((name) => /^params\.json\.corrupt-/.test(name));
    assert.equal(moved.length, 1, readdirSync(stateDir).join(' '));
    assert.equal(readFileSync(path.join(stateDir, moved[0]), 'utf8'),
                 '{"format": 1, "patch": {"overlay": ');
    const params = (await call('GET', '/api/v1/params')).body;
    assert.equal(params.overlay.min_distance_mm, 100);
    assert.equal(params.overlay.max_distance_mm, 1500);
    assert.equal(params.overlay.alpha, 0.55);
    // It keeps working: a change is saved again.
    assert.equal((await patch({ overlay: { alpha: 0.5 } })).status, 200);
    stateFilesParse();
  });
});

describe('server C: a small dive with closed reads (access.open_reads "never")', () => {
  let server;
  let dir;
  const call = client(() => server);

  before(async () => {
    dir = mkdtempSync(path.join(tmpdir(), 'rovdepth-live-c-'));
    const config = writeConfig(dir, (c) => { smallDive(c); c.access = { open_reads: 'never' }; });
    server = await startServer({ extraArgs: ['--state-dir', path.join(dir, 'state')], env: TOKENS,
                                 config });
  });
  after(async () => {
    if (server) await server.stop();
    rmSync(dir, { recursive: true, force: true });
  });

  // The status and headers of a streaming answer (the body is not read past its start).
  async function streamHead(route, token) {
    const controller = new AbortController();
    const response = await fetch(`${server.baseUrl}${route}`, {
      headers: token ? { authorization: `Bearer ${token}` } : {}, signal: controller.signal,
    });
    const type = response.headers.get('content-type') ?? '';
    let body;
    if (response.status === 200) controller.abort(); else body = await response.json();
    const check = validate({ method: 'GET', route, status: response.status, contentType: type, body });
    assert.ok(check.valid, `${route} ${response.status}: ${check.errors.join('; ')}`);
    return response.status;
  }

  it('none / observer / pilot x every route', async () => {
    const reads = ['/api/v1/status', '/api/v1/snapshot/overlay.jpg', '/api/v1/snapshot/distance.png',
                   '/api/v1/snapshot/cloud.ply', '/api/v1/params', '/api/v1/params/schema',
                   '/api/v1/params/history', '/api/v1/presets', '/api/v1/presets/turbid'];
    const roles = [['none', null], ['observer', OBSERVER], ['pilot', PILOT]];
    for (const [role, token] of roles) {
      for (const route of reads) {
        const template = route.startsWith('/api/v1/presets/') ? '/api/v1/presets/{name}' : route;
        const { status } = await call('GET', route, { token, template });
        assert.equal(status, token ? 200 : 401, `${role} GET ${route}`);
      }
      for (const route of ['/stream/overlay.mjpg', '/stream/left.mjpg', '/stream/right.mjpg',
                           '/stream/distance.mjpg'])
        assert.equal(await streamHead(route, token), token ? 200 : 401, `${role} GET ${route}`);
      assert.equal((await call('GET', '/api/v1/openapi.json', { token })).status, 200,
                   `${role} GET openapi`);

      const writeStatus = { none: 401, observer: 403 }[role];
      const writes = [
        ['PATCH', '/api/v1/params', '/api/v1/params', { overlay: { alpha: 0.5 } }, MERGE_PATCH, 200],
        ['PUT', `/api/v1/presets/m-${role}`, '/api/v1/presets/{name}', { overlay: { alpha: 0.4 } },
         'application/json', 201],
        ['POST', `/api/v1/presets/m-${role}/apply`, '/api/v1/presets/{name}/apply', undefined,
         undefined, 200],
        ['DELETE', `/api/v1/presets/m-${role}`, '/api/v1/presets/{name}', undefined, undefined, 204],
      ];
      for (const [method, route, template, body, contentType, pilotStatus] of writes) {
        const answer = await call(method, route, { token, template, body, contentType });
        assert.equal(answer.status, writeStatus ?? pilotStatus,
                     `${role} ${method} ${route}: ${JSON.stringify(answer.body).slice(0, 200)}`);
        if (answer.status === 401) assert.match(answer.headers.get('www-authenticate'), /^Bearer/);
      }
      // Log in with the role's token (none: no token in the body) and out again.
      const login = await call('POST', '/api/v1/session', { token: null,
                                                            body: token ? { token } : {} });
      assert.equal(login.status, token ? 200 : 422, `${role} POST session ${JSON.stringify(login.body)}`);
      if (token) {
        assert.equal(login.body.role, role);
        const cookie = login.headers.get('set-cookie').split(';')[0];
        const logout = await call('DELETE', '/api/v1/session', { token: null, headers: { cookie } });
        assert.equal(logout.status, 204);
      }
    }
  });

  it('the session cookie: HttpOnly SameSite=Strict, Origin checked, ended by DELETE', async () => {
    const own = server.baseUrl;
    const login = await call('POST', '/api/v1/session', { token: null, body: { token: PILOT },
                                                          headers: { origin: own } });
    assert.equal(login.status, 200);
    const setCookie = login.headers.get('set-cookie');
    assert.match(setCookie, /^rovdepth_session=[0-9a-f]{64};/);
    assert.match(setCookie, /HttpOnly/);
    assert.match(setCookie, /SameSite=Strict/);
    const cookie = setCookie.split(';')[0];
    const patchWith = (origin) => call('PATCH', '/api/v1/params', {
      token: null, body: { overlay: { alpha: 0.35 } }, contentType: MERGE_PATCH,
      headers: { cookie, ...(origin ? { origin } : {}) } });
    assert.equal((await patchWith(own)).status, 200);
    const foreign = await patchWith('http://evil.example');
    assert.equal(foreign.status, 403);
    assert.equal(foreign.body.error.code, 'origin_refused');
    assert.equal((await call('GET', '/api/v1/status', { token: null, headers: { cookie } })).status, 200);
    const logout = await call('DELETE', '/api/v1/session', { token: null, headers: { cookie, origin: own } });
    assert.equal(logout.status, 204);
    assert.equal((await patchWith(own)).status, 401);
    assert.equal((await call('GET', '/api/v1/status', { token: null, headers: { cookie } })).status, 401);
  });

  it('both sockets: a role needed (Bearer or cookie), a foreign Origin refused', async () => {
    const login = await call('POST', '/api/v1/session', { token: null, body: { token: OBSERVER } });
    const cookie = login.headers.get('set-cookie').split(';')[0];
    const own = server.baseUrl;
    // The refusals' HTTP answers, checked after everything else (shared/openapi.json lists 401
    // and 403 for the upgrade).
    const answers = [];
    const expectRefused = (refusal, route, status) => {
      if (refusal.status !== status) {
        answers.push(`${route}: expected ${status}, got ${refusal.message}`);
        return;
      }
      const check = validate({ method: 'GET', route, status: refusal.status,
                               contentType: refusal.contentType, body: refusal.body });
      if (!check.valid) answers.push(`${route} ${status}: ${check.errors.join('; ')}`);
    };
    for (const route of ['/ws/v1/telemetry', '/ws/v1/cloud']) {
      const url = `ws://${server.host}:${server.port}${route}`;
      const refusal = await openSocket(url).then((s) => { s.close(); return null; }, (e) => e);
      assert.ok(refusal, `${route}: opened without a role`);
      expectRefused(refusal, route, 401);
      for (const [how, headers] of [['an observer Bearer token', { authorization: `Bearer ${OBSERVER}` }],
                                    ['the session cookie and its own Origin', { cookie, origin: own }]]) {
        const socket = await openSocket(url, { headers }).catch((error) =>
            assert.fail(`${route} with ${how}: ${error.status ?? error.message}`));
        const message = await new Promise((resolve) => socket.once('message', resolve));
        assert.ok(message.length > 0);
        socket.close();
      }
      const foreign = await openSocket(url, { headers: { cookie, origin: 'http://evil.example' } })
          .then((s) => { s.close(); return null; }, (e) => e);
      assert.ok(foreign, `${route}: opened from a foreign Origin`);
      expectRefused(foreign, route, 403);
    }
    assert.deepEqual(answers, [], 'refused upgrades answered otherwise than documented');
  });
});
