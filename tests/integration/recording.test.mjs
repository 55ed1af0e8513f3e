// Issue 9 §4 against the real server: the pilot records the synthetic dive over REST, the
// recording holds every pair and the joint samples, and a second server replaying it
// (source.type recording, joints.type recording, the config from the manifest) measures the same
// nearest-surface distance for every frame both runs measured, compared frame by frame through
// the telemetry; an observer may not record; a bad body is named.

import { execFileSync, spawnSync } from 'node:child_process';
import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdtempSync, readFileSync, readdirSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import WebSocket from 'ws';

import { apiCall, smallDive } from './http_client.mjs';
import { startServer } from './server.mjs';

const PILOT = 'pilot-token-for-recording-tests-0123456789';
const OBSERVER = 'observer-token-for-recording-tests-0123456789';
const TOKENS = { ROVDEPTH_PILOT_TOKEN: PILOT, ROVDEPTH_OBSERVER_TOKEN: OBSERVER };
const HERE = path.dirname(fileURLToPath(import.meta.url));
const DIVE_CONFIG = path.resolve(HERE, '../../config/synthetic-dive.json');
const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
// The tools sit beside the server binary.
const tool = (name) => path.join(path.dirname(process.env.ROVDEPTH_BIN), name);

// The dive at a quarter of the size: its frames are small enough that recording them does not
// starve the matcher on two cores.
function smallDiveConfig(dir) {
  const config = JSON.parse(readFileSync(DIVE_CONFIG, 'utf8'));
  config.arm = path.resolve(path.dirname(DIVE_CONFIG), config.arm);
  smallDive(config);
  const file = path.join(dir, 'config.json');
  writeFileSync(file, JSON.stringify(config, null, 1));
  return file;
}

async function call(server, method, route, { token = PILOT, body } = {}) {
  const { status, body: parsed } = await apiCall(server.baseUrl, method, route, { token, body });
  return { status, body: parsed };
}

// Every telemetry frame's nearest surface, by frame sequence, until stop() is called.
function watchDistances(server) {
  const bySequence = new Map();
  const socket = new WebSocket(`ws://${server.host}:${server.port}/ws/v1/telemetry`,
                               { headers: { authorization: `Bearer ${PILOT}` } });
  socket.on('message', (data) => {
    const message = JSON.parse(data.toString());
    if (message.type !== 'frame' || message.nearest_surface?.distance_mm == null) return;
    bySequence.set(message.sequence, {
      distanceMm: message.nearest_surface.distance_mm,
      jointsDeg: message.joints_deg,
    });
  });
  const opened = new Promise((resolve, reject) => {
    socket.once('open', resolve);
    socket.once('error', reject);
  });
  return { bySequence, opened, stop: () => socket.close() };
}

describe('recording the dive and replaying it', () => {
  let dir;
  let live;
  let replay;
  let recording;
  const liveDistances = new Map();

  before(async () => {
    dir = mkdtempSync(path.join(tmpdir(), 'rovdepth-recording-'));
    live = await startServer({ extraArgs: ['--state-dir', path.join(dir, 'state')], env: TOKENS,
                               config: smallDiveConfig(dir) });
  });
  after(async () => {
    if (live) await live.stop();
    if (replay) await replay.stop();
    rmSync(dir, { recursive: true, force: true });
  });

  it('refuses an observer, a bad action and a bad name, and a stop with nothing to stop', async () => {
    const observer = await call(live, 'POST', '/api/v1/recording',
                                { token: OBSERVER, body: { action: 'start' } });
    assert.equal(observer.status, 403);
    const bad = await call(live, 'POST', '/api/v1/recording', { body: { action: 'pause' } });
    assert.equal(bad.status, 422);
    assert.match(bad.body.error.message, /\/action = "pause": expected "start" or "stop"/);
    const name = await call(live, 'POST', '/api/v1/recording',
                            { body: { action: 'start', name: '../etc' } });
    assert.equal(name.status, 422);
    assert.match(name.body.error.message, /expected 1-64 of/);
    const stop = await call(live, 'POST', '/api/v1/recording', { body: { action: 'stop' } });
    assert.equal(stop.status, 409);
    const full = await call(live, 'POST', '/api/v1/recording',
                            { body: { action: 'start', min_free_mb: 9e6 } });
    assert.equal(full.status, 507, JSON.stringify(full.body));
    assert.match(full.body.error.message, /disk full/);
    const state = await call(live, 'GET', '/api/v1/recording', { token: OBSERVER });
    assert.equal(state.status, 200);
    assert.equal(state.body.recording, false);
  });

  it('records a few seconds of the dive: every pair written, the joints beside them', async () => {
    const watcher = watchDistances(live);
    await watcher.opened;
    await sleep(1000);  // the first frames measured
    const started = await call(live, 'POST', '/api/v1/recording',
                               { body: { action: 'start', name: 'dive-test' } });
    assert.equal(started.status, 201, JSON.stringify(started.body));
    assert.equal(started.body.state, 'recording');
    const again = await call(live, 'POST', '/api/v1/recording', { body: { action: 'start' } });
    assert.equal(again.status, 409);
    await sleep(4000);
    const during = await call(live, 'GET', '/api/v1/recording');
    assert.equal(during.body.recording, true);
    assert.ok(during.body.current.frames > 0, JSON.stringify(during.body));
    const stopped = await call(live, 'POST', '/api/v1/recording', { body: { action: 'stop' } });
    assert.equal(stopped.status, 200, JSON.stringify(stopped.body));
    assert.ok(['finishing', 'complete'].includes(stopped.body.state), stopped.body.state);
    watcher.stop();
    // The pairs still queued are written after the answer: GET says when it is complete.
    const deadline = Date.now() + 20000;
    for (;;) {
      const state = await call(live, 'GET', '/api/v1/recording');
      if (state.body.last?.state === 'complete') {
        recording = state.body.last;
        break;
      }
      assert.ok(Date.now() < deadline, `not complete: ${JSON.stringify(state.body)}`);
      await sleep(100);
    }
    assert.equal(recording.state, 'complete');
    assert.ok(recording.frames >= 10, `${recording.frames} frames in 4 s at 10 fps`);
    // Generous: the recording yields to the pipeline, and CI machines are loaded.
    assert.ok(recording.dropped_frames <= recording.frames,
              `${recording.dropped_frames} of ${recording.frames} dropped`);
    assert.ok(recording.joint_samples >= 100, `${recording.joint_samples} joint samples in 4 s at 50 Hz`);
    for (const [sequence, value] of watcher.bySequence) liveDistances.set(sequence, value);

    const folder = recording.folder;
    const manifest = JSON.parse(readFileSync(path.join(folder, 'manifest.json'), 'utf8'));
    assert.equal(manifest.state, 'complete');
    assert.equal(manifest.frames, recording.frames);
    assert.equal(manifest.config.source.type, 'synthetic');
    const lines = readFileSync(path.join(folder, 'frames.csv'), 'utf8').trim().split('\n').slice(1);
    assert.equal(lines.length, recording.frames);
    for (const line of lines) {
      const [, , , left, right] = line.split(',');
      assert.ok(existsSync(path.join(folder, left)) && existsSync(path.join(folder, right)), line);
    }
    assert.deepEqual(readdirSync(path.join(folder, 'frames')).filter((f) => f.endsWith('.tmp')), []);
    console.log(`figures: recorded ${recording.frames} pairs (${recording.dropped_frames} dropped), ` +
                `${recording.joint_samples} joint samples, ${(recording.bytes / 1e6).toFixed(1)} MB ` +
                `in ${recording.seconds.toFixed(1)} s`);
  });

  // The config a recording ran with, its source and joints replaced by the recording's.
  function replayConfig(folder, name) {
    const manifest = JSON.parse(readFileSync(path.join(folder, 'manifest.json'), 'utf8'));
    const config = manifest.config;
    config.name = name;
    config.source = { type: 'recording', folder };
    config.joints = { type: 'recording' };
    delete config.state;
    delete config.access;
    const file = path.join(dir, `${name}.json`);
    writeFileSync(file, JSON.stringify(config, null, 1));
    return file;
  }

  it('rovdepth-replay measures every recorded pair, frame by frame, as the live run did', () => {
    const csv = execFileSync(tool('rovdepth-replay'), ['--config', replayConfig(recording.folder, 'frames')],
                             { encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });
    const rows = csv.trim().split('\n').slice(1).map((line) => line.split(','));
    assert.equal(rows.length, recording.frames, 'one line per recorded pair');
    let compared = 0, otherSample = 0;
    for (const [sequence, , nearest, , ...q] of rows) {
      const live = liveDistances.get(Number(sequence));
      if (!live || nearest === '') continue;
      if (live.jointsDeg.some((value, j) => Math.abs(value - Number(q[j])) > 0.0015)) {
        otherSample++;
        continue;
      }
      compared++;
      assert.ok(Math.abs(live.distanceMm - Number(nearest)) <= 0.05,
                `frame ${sequence}: ${live.distanceMm} mm live, ${nearest} mm frame by frame`);
    }
    assert.ok(compared >= 5, `${compared} frames compared`);
    assert.ok(otherSample <= Math.max(3, compared / 3), `${otherSample} took another joint sample`);
    console.log(`figures: rovdepth-replay: ${rows.length} pairs, ${compared} compared with the live ` +
                `run, ${otherSample} took the neighbouring joint sample`);
    const refused = spawnSync(tool('rovdepth-replay'), ['--config', DIVE_CONFIG], { encoding: 'utf8' });
    assert.equal(refused.status, 2);
    assert.match(refused.stderr, /\/source\/type = "synthetic": expected "recording"/);
  });

  it('rovdepth-record records a config\'s inputs without a server', () => {
    const out = path.join(dir, 'tool-recording');
    const run = spawnSync(tool('rovdepth-record'),
                          ['--config', smallDiveConfig(dir), '--out', out, '--seconds', '2'],
                          { encoding: 'utf8', timeout: 60000 });
    assert.equal(run.status, 0, run.stderr);
    assert.match(run.stderr, /rovdepth-record: \d+ pairs \(\d+ dropped\)/);
    const manifest = JSON.parse(readFileSync(path.join(out, 'manifest.json'), 'utf8'));
    assert.equal(manifest.state, 'complete');
    assert.ok(manifest.frames >= 5, `${manifest.frames} pairs in 2 s at 10 fps`);
    assert.ok(manifest.joint_samples >= 25, `${manifest.joint_samples} joint samples in 2 s`);
    const again = spawnSync(tool('rovdepth-record'),
                            ['--config', smallDiveConfig(dir), '--out', out, '--seconds', '1'],
                            { encoding: 'utf8', timeout: 60000 });
    assert.equal(again.status, 2);
    assert.match(again.stderr, /exists and is not empty/);
  });

  it('replays to the same distances, frame by frame', async () => {
    const file = replayConfig(recording.folder, 'replay');
    // The live server is stopped first: the replay has the two cores to itself, as the live run
    // had, so it measures (rather than drops) about as many frames.
    await live.stop();
    live = null;
    replay = await startServer({ extraArgs: ['--state-dir', path.join(dir, 'state-replay')],
                                 env: TOKENS, config: file });
    const watcher = watchDistances(replay);
    await watcher.opened;
    const seconds = recording.seconds + 3;
    await sleep(seconds * 1000);
    watcher.stop();
    const status = await call(replay, 'GET', '/api/v1/status');
    assert.equal(status.body.inputs.stereo.type, 'recording');
    assert.equal(status.body.inputs.joints.type, 'recording');

    const common = [...watcher.bySequence.keys()].filter((s) => liveDistances.has(s));
    assert.ok(common.length >= 5,
              `only ${common.length} frames measured in both runs (live ${liveDistances.size}, ` +
              `replay ${watcher.bySequence.size})`);
    // Same pair and same joint sample in, same distance out. The pipeline takes the joint sample
    // nearest the capture time among those there when matching ends; with this small dive a
    // match can end before the arm's next sample arrives, so a run may take the one before: such
    // frames are counted (and must be few), not compared.
    let worst = 0;
    let otherSample = 0;
    for (const sequence of common) {
      const a = liveDistances.get(sequence), b = watcher.bySequence.get(sequence);
      if (a.jointsDeg.some((q, j) => Math.abs(q - b.jointsDeg[j]) > 1e-6)) {
        otherSample++;
        continue;
      }
      worst = Math.max(worst, Math.abs(a.distanceMm - b.distanceMm));
      assert.ok(Math.abs(a.distanceMm - b.distanceMm) <= 0.01,
                `frame ${sequence}: ${a.distanceMm} mm live, ${b.distanceMm} mm replayed`);
    }
    assert.ok(otherSample <= Math.max(3, common.length / 3),
              `${otherSample} of ${common.length} frames took another joint sample in the replay`);
    console.log(`figures: ${common.length} frames compared, largest difference ${worst} mm; ` +
                `${otherSample} took the neighbouring joint sample`);
    // The replay's end is reported.
    assert.equal(status.body.inputs.stereo.state, 'timed out');
    assert.match(status.body.inputs.stereo.reason, /the recording ended after \d+ frames/);
  });
});
