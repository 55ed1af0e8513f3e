// Issue 11 §4 against the real server: a rig fed with opencv-doc's chessboard pairs
// (source.type files, 640x480, 9x6 inner corners) is calibrated over REST as the Calibrate
// window does it: the live detection sees the board, views are captured by hand and
// automatically (each pair is held for 2 s, so the board stands still), a Zhang run gives a
// sub-pixel RMS, a view is dropped and the run repeated, the result is applied (frames keep
// coming, the rectification changes) and saved (the config rewritten, the previous file kept,
// a restarted server runs the saved calibration). An observer reads but is refused every write.
// Exits 77 (skipped) without opencv-doc's images.

import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync, symlinkSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import WebSocket from 'ws';

import { apiCall, pollUntil } from './http_client.mjs';
import { responseValidator } from './openapi_check.mjs';
import { startServer } from './server.mjs';

const DATA = '/usr/share/doc/opencv-doc/examples/data';
const PAIRS = [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14].map((n) => String(n).padStart(2, '0'));
if (!PAIRS.every((n) => existsSync(`${DATA}/left${n}.jpg`) && existsSync(`${DATA}/right${n}.jpg`))) {
  console.log(`# skipped: opencv-doc's chessboard pairs are not in ${DATA} (apt install opencv-doc)`);
  process.exit(77);
}

const PILOT = 'pilot-token-for-calibration-tests-0123456789';
const OBSERVER = 'observer-token-for-calibration-tests-0123456789';
const TOKENS = { ROVDEPTH_PILOT_TOKEN: PILOT, ROVDEPTH_OBSERVER_TOKEN: OBSERVER };
const HERE = path.dirname(fileURLToPath(import.meta.url));
const DIVE_CONFIG = path.resolve(HERE, '../../config/synthetic-dive.json');
const HOLD_FRAMES = 8;  // each pair this many frames ...
const FPS = 4;          // ... at this rate: 2 s still (the detection runs at a low priority)
const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

// The pairs as a sequence in which each is repeated HOLD_FRAMES times (links, sorted by name).
function heldPairs(dir) {
  const frames = path.join(dir, 'frames');
  mkdirSync(frames);
  for (const n of PAIRS) {
    for (let r = 0; r < HOLD_FRAMES; ++r) {
      symlinkSync(`${DATA}/left${n}.jpg`, path.join(frames, `left_${n}_${r}.jpg`));
      symlinkSync(`${DATA}/right${n}.jpg`, path.join(frames, `right_${n}_${r}.jpg`));
    }
  }
  return frames;
}

// The dive's config with the files as its source and a rough guess of a 640x480 rig.
function filesConfig(dir) {
  const config = JSON.parse(readFileSync(DIVE_CONFIG, 'utf8'));
  config.name = 'calibration test';
  config.arm = path.resolve(path.dirname(DIVE_CONFIG), config.arm);
  const guess = { fx_px: 500, fy_px: 500, cx_px: 320, cy_px: 240, skew: 0, k1: 0, k2: 0, p1: 0, p2: 0, k3: 0 };
  config.rig = {
    image_width_px: 640, image_height_px: 480, left: guess, right: { ...guess },
    right_from_left: { rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], translation_mm: [-80, 0, 0] },
  };
  const frames = heldPairs(dir);
  config.source = { type: 'files', left: `${frames}/left_*.jpg`, right: `${frames}/right_*.jpg`, fps: FPS, loop: true };
  config.matcher = { type: 'sgbm', sgbm: { ...config.matcher.sgbm, disp_max: 63, threads: 1 } };
  const file = path.join(dir, 'config.json');
  writeFileSync(file, JSON.stringify(config, null, 1));
  return file;
}

describe('calibrating the running rig over REST', () => {
  let dir;
  let server;
  let configFile;
  let originalConfig;
  let check;
  let result;
  let fPxBefore;
  let fPxAfter;

  async function call(method, route, { token = PILOT, body, template } = {}) {
    const answer = await apiCall(server.baseUrl, method, route, { token, body });
    const verdict = check({ method, route: template ?? route, status: answer.status,
                            contentType: answer.contentType, body: answer.body });
    assert.ok(verdict.valid, `${method} ${route} ${answer.status} is not as documented: ` +
                             `${verdict.errors.join('; ')}\n${answer.text.slice(0, 2000)}`);
    return { status: answer.status, body: answer.body };
  }
  const state = async (token = PILOT) => (await call('GET', '/api/v1/calibration', { token })).body;

  const waitFor = async (predicate, what, timeoutMs) =>
    (await pollUntil(() => state(), predicate, what,
                     { timeoutMs, intervalMs: 100, describe: (s) => JSON.stringify(s).slice(0, 1500) })).status;
  const runTo = async (method) => {
    const started = await call('POST', '/api/v1/calibration/run', { body: { method } });
    assert.equal(started.status, 202, JSON.stringify(started.body));
    return waitFor((s) => s.run.state === 'done' || s.run.state === 'failed', 'the run ended', 120000);
  };

  before(async () => {
    check = await responseValidator();
    dir = mkdtempSync(path.join(tmpdir(), 'rovdepth-calibration-'));
    configFile = filesConfig(dir);
    originalConfig = readFileSync(configFile, 'utf8');
    server = await startServer({ extraArgs: ['--state-dir', path.join(dir, 'state')], env: TOKENS,
                                 config: configFile });
  });
  after(async () => {
    if (server) await server.stop();
    rmSync(dir, { recursive: true, force: true });
  });

  it('lets an observer read and refuses its writes; names a bad body, action and state', async () => {
    const read = await state(OBSERVER);
    assert.deepEqual(read.board, { cols: 9, rows: 6, square_mm: 25 });
    assert.deepEqual(read.image, { width_px: 640, height_px: 480 });
    for (const action of ['capture', 'auto', 'run', 'drop', 'apply', 'save', 'reset', 'board']) {
      const refused = await call('POST', `/api/v1/calibration/${action}`, { token: OBSERVER, body: {} });
      assert.equal(refused.status, 403, action);
      assert.equal(refused.body.error.code, 'forbidden');
    }
    const method = await call('POST', '/api/v1/calibration/run', { body: { method: 'tsai' } });
    assert.equal(method.status, 422);
    assert.match(method.body.error.message, /\/method = "tsai": expected "zhang" or "rahman-krouglicof"/);
    const few = await call('POST', '/api/v1/calibration/run', { body: {} });
    assert.equal(few.status, 409);
    assert.match(few.body.error.message, /too few views: 0 captured, expected at least 3/);
    const nothing = await call('POST', '/api/v1/calibration/apply', { body: {} });
    assert.equal(nothing.status, 409);
    assert.equal(nothing.body.error.code, 'no_result');
    const unknown = await call('POST', '/api/v1/calibration/calibrate', { body: {},
                                                                           template: '/api/v1/calibration/capture' });
    assert.equal(unknown.status, 404);
    const board = await call('POST', '/api/v1/calibration/board', { body: { cols: 1, rows: 6, square_mm: 25 } });
    assert.equal(board.status, 422);
    const auto = await call('POST', '/api/v1/calibration/auto', { body: { on: 'yes' } });
    assert.equal(auto.status, 422);
    assert.match(auto.body.error.message, /\/on: expected true or false/);
  });

  it('detects the board live and captures it by hand, once per frame', async () => {
    const seen = await waitFor((s) => s.detection?.left.found && s.detection?.right.found,
                               'the board seen in both cameras', 20000);
    assert.equal(seen.detection.left.corners.length, 54);
    assert.equal(seen.detection.right.corners.length, 54);
    assert.equal(seen.detection.left_rectified.length, 54);
    console.log(`# detection of the board in both 640x480 images: ${seen.detection.seconds} s`);
    for (const [u, v] of seen.detection.left.corners) assert.ok(u >= 0 && u < 640 && v >= 0 && v < 480, `${u},${v}`);
    const first = await call('POST', '/api/v1/calibration/capture', { body: {} });
    assert.equal(first.status, 201, JSON.stringify(first.body));
    assert.equal(first.body.name, 'view-01');
    assert.ok(existsSync(first.body.left_file) && existsSync(first.body.right_file));
    assert.match(first.body.left_file, /calibration\/session-\d{8}-\d{6}\/left_01\.png$/);
    // The same detection again is refused; a newer frame's is a new view.
    const again = await call('POST', '/api/v1/calibration/capture', { body: {} });
    if (again.status === 201) assert.notEqual(again.body.sequence, first.body.sequence);
    else assert.equal(again.body.error.code, 'already_captured');
    const after = await state();
    assert.ok(after.coverage.left.fraction > 0, JSON.stringify(after.coverage));
    assert.ok(after.coverage.right.fraction > 0);
  });

  it('captures automatically while the board stands still and adds coverage', async () => {
    const before = await state();
    const on = await call('POST', '/api/v1/calibration/auto', { body: { on: true } });
    assert.equal(on.status, 200);
    assert.equal(on.body.on, true);
    // Most of opencv-doc's boards lie over the middle of the image: only some add coverage.
    const enough = await waitFor((s) => s.views.length >= before.views.length + 3,
                                 '3 views captured automatically', 90000);
    await call('POST', '/api/v1/calibration/auto', { body: { on: false } });
    assert.ok(enough.auto.captured >= 3, JSON.stringify(enough.auto));
    const sequences = enough.views.map((v) => v.sequence);
    assert.equal(new Set(sequences).size, sequences.length, 'one view per frame');
    assert.ok(enough.coverage.left.fraction > before.coverage.left.fraction);
  });

  it('runs Rahman–Krouglicof to a sub-pixel RMS', async () => {
    const done = await runTo('rahman-krouglicof');
    assert.equal(done.run.state, 'done', done.run.error);
    assert.equal(done.run.method, 'rahman-krouglicof');
    assert.equal(done.result.method, 'rahman-krouglicof');
    assert.ok(done.result.rms_px > 0 && done.result.rms_px < 1, `rms ${done.result.rms_px} px`);
    console.log(`# rahman-krouglicof: rms ${done.result.rms_px} px over ${done.views.length} views in ${done.result.seconds} s`);
  });

  it('runs Zhang to a sub-pixel RMS, with residuals per view; a dropped view leaves the next run', async () => {
    const done = await runTo('zhang');
    assert.equal(done.run.state, 'done', done.run.error);
    assert.equal(done.run.progress, 1);
    result = done.result;
    assert.equal(result.method, 'zhang');
    assert.ok(result.rms_px > 0 && result.rms_px < 1, `rms ${result.rms_px} px`);
    console.log(`# zhang: rms ${result.rms_px} px over ${done.views.length} views in ${result.seconds} s`);
    for (const view of done.views) {
      assert.ok(view.rms_left_px > 0 && view.rms_left_px < 3, JSON.stringify(view));
      assert.ok(view.rms_right_px > 0 && view.rms_right_px < 3, JSON.stringify(view));
      assert.equal(typeof view.used, 'boolean');
    }
    const dropped = done.views[0].name;
    const drop = await call('POST', '/api/v1/calibration/drop', { body: { view: dropped } });
    assert.equal(drop.status, 200);
    assert.equal(drop.body.views, done.views.length - 1);
    const missing = await call('POST', '/api/v1/calibration/drop', { body: { view: dropped } });
    assert.equal(missing.status, 404);
    const rerun = await runTo('zhang');
    assert.equal(rerun.run.state, 'done', rerun.run.error);
    assert.equal(rerun.result.views.length, done.views.length - 1);
    assert.ok(!rerun.result.views.some((v) => v.name === dropped));
    assert.ok(rerun.result.rms_px < 1, `rms ${rerun.result.rms_px} px`);
    result = rerun.result;
  });

  it('applies the result: frames keep coming, rectified with the new calibration', async () => {
    const frames = [];
    const socket = new WebSocket(`ws://${server.host}:${server.port}/ws/v1/telemetry`,
                                 { headers: { authorization: `Bearer ${PILOT}` } });
    socket.on('message', (data) => {
      const message = JSON.parse(data.toString());
      if (message.type === 'frame' && message.camera) frames.push({ sequence: message.sequence, fPx: message.camera.f_px });
    });
    await new Promise((resolve, reject) => { socket.once('open', resolve); socket.once('error', reject); });
    try {
      const deadline = Date.now() + 15000;
      while (frames.length === 0) {
        assert.ok(Date.now() < deadline, 'no telemetry frame');
        await sleep(100);
      }
      fPxBefore = frames.at(-1).fPx;
      const observer = await call('POST', '/api/v1/calibration/apply', { token: OBSERVER, body: {} });
      assert.equal(observer.status, 403);
      const applyStart = Date.now();
      const applied = await call('POST', '/api/v1/calibration/apply', { body: {} });
      assert.equal(applied.status, 200, JSON.stringify(applied.body));
      const from = applied.body.applies_from_frame;
      console.log(`# apply answered in ${Date.now() - applyStart} ms`);
      while (!frames.some((f) => f.sequence >= from + 2)) {
        assert.ok(Date.now() < deadline + 15000, `no frame from ${from} on: ${JSON.stringify(frames.slice(-3))}`);
        await sleep(100);
      }
      const later = frames.filter((f) => f.sequence >= from);
      fPxAfter = later[0].fPx;
      assert.ok(later.every((f) => f.fPx === fPxAfter), JSON.stringify(later));
      assert.ok(Math.abs(fPxAfter - fPxBefore) > 1, `f ${fPxBefore} px before, ${fPxAfter} px after`);
    } finally {
      socket.close();
    }
    const params = await call('GET', '/api/v1/params');
    assert.ok(Math.abs(params.body.rig.left.fx_px - result.rig.left.fx_px) < 1e-6,
              `params ${params.body.rig.left.fx_px}, result ${result.rig.left.fx_px}`);
    assert.ok((await state()).applied.applies_from_frame >= 0);
  });

  it('saves to the config, keeping the previous file, and a restart runs the saved calibration', async () => {
    const observer = await call('POST', '/api/v1/calibration/save', { token: OBSERVER, body: {} });
    assert.equal(observer.status, 403);
    assert.equal(readFileSync(configFile, 'utf8'), originalConfig);
    const saved = await call('POST', '/api/v1/calibration/save', { body: {} });
    assert.equal(saved.status, 200, JSON.stringify(saved.body));
    assert.equal(saved.body.file, configFile);
    assert.match(saved.body.backup, /config\.backup-\d+\.json$/);
    assert.equal(readFileSync(saved.body.backup, 'utf8'), originalConfig, 'the backup is the previous file');
    const written = JSON.parse(readFileSync(configFile, 'utf8'));
    assert.ok(Math.abs(written.rig.left.fx_px - result.rig.left.fx_px) < 1e-6);
    assert.ok(Math.abs(written.rig.right.cx_px - result.rig.right.cx_px) < 1e-6);
    assert.equal(written.source.type, 'files', 'the rest of the file as it was');
    assert.equal(written.name, 'calibration test');

    await server.stop();
    server = await startServer({ extraArgs: ['--state-dir', path.join(dir, 'state')], env: TOKENS,
                                 config: configFile });
    const params = await call('GET', '/api/v1/params');
    assert.ok(Math.abs(params.body.rig.left.fx_px - result.rig.left.fx_px) < 1e-6);
    const socket = new WebSocket(`ws://${server.host}:${server.port}/ws/v1/telemetry`,
                                 { headers: { authorization: `Bearer ${PILOT}` } });
    const fPx = await new Promise((resolve, reject) => {
      const timer = setTimeout(() => reject(new Error('no telemetry frame after the restart')), 15000);
      socket.on('message', (data) => {
        const message = JSON.parse(data.toString());
        if (message.type === 'frame' && message.camera) {
          clearTimeout(timer);
          resolve(message.camera.f_px);
        }
      });
      socket.once('error', reject);
    });
    socket.close();
    assert.ok(Math.abs(fPx - fPxAfter) < 0.01, `f ${fPx} px after the restart, ${fPxAfter} px applied`);
  });
});
