// Issue 9 §2 against the real server: config/fake-gige.json with two arv-fake-gv-camera-0.8 that
// this process starts (127.0.0.1 and 127.0.0.2: run inside tests/support/in_gige_namespace.sh).
// The overlay streams; a camera killed shows in the status, named, and the stereo frame goes
// stale (the video's NO SIGNAL banner) within the staleness limit; the camera restarted brings
// frames back with no restart of the server. Prints the kill -> NO SIGNAL and restart -> frames
// figures.

import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { pollUntil, readMjpegParts } from './http_client.mjs';
import { responseValidator } from './openapi_check.mjs';
import { startServer } from './server.mjs';

const repo = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');
const config = path.join(repo, 'config', 'fake-gige.json');

// A fake camera as a child process; kill() is a pulled cable (SIGKILL).
function fakeCamera(address, serial) {
  const child = spawn('arv-fake-gv-camera-0.8', ['-i', address, '-s', serial],
                      { stdio: 'ignore' });
  const exited = new Promise((resolve) => child.on('exit', resolve));
  return {
    async kill() {
      child.kill('SIGKILL');
      await exited;
    },
  };
}

let validate;
async function status(server) {
  const answer = await fetch(new URL('api/v1/status', server.baseUrl + '/'));
  assert.equal(answer.status, 200);
  const body = await answer.json();
  const { valid, errors } = validate({ method: 'GET', route: '/api/v1/status', status: 200,
                                       contentType: answer.headers.get('content-type'), body });
  assert.ok(valid, errors.join('\n'));
  return body;
}

const statusWhen = (server, predicate, what, timeoutMs = 30000) =>
  pollUntil(() => status(server), predicate, what, {
    timeoutMs,
    intervalMs: 25,
    describe: (s) => `inputs.stereo ${JSON.stringify(s?.inputs?.stereo)}, fresh ${
        JSON.stringify(s?.fresh)}`,
  });

const stereoOk = (s) => s.inputs?.stereo?.state === 'ok' && s.fresh?.stereo === true;

describe('two fake GigE cameras feed the server', () => {
  let server, folder;
  let left, right;
  before(async () => {
    validate = await responseValidator();
    folder = mkdtempSync(path.join(tmpdir(), 'rovdepth-gige-'));
    left = fakeCamera('127.0.0.1', 'ROVL');
    right = fakeCamera('127.0.0.2', 'ROVR');
    server = await startServer({ config, extraArgs: ['--state-dir', folder] });
  });
  after(async () => {
    await server?.stop();
    await left?.kill();
    await right?.kill();
    if (folder) rmSync(folder, { recursive: true, force: true });
  });

  it('streams the overlay from the cameras', async () => {
    const { status: s } = await statusWhen(server, stereoOk, 'stereo ok');
    assert.equal(s.inputs.stereo.type, 'gige');
    assert.match(s.inputs.stereo.channels[0].detail, /127\.0\.0\.1: [0-9.]+ frames\/s/);
    assert.match(s.inputs.stereo.channels[1].detail, /127\.0\.0\.2: [0-9.]+ frames\/s/);
    assert.ok(s.inputs.stereo.counters.pairs > 0);
    assert.ok(s.inputs.stereo.counters['bytes/s'] > 0);
    const { parts } = await readMjpegParts(server.host, server.port, '/stream/overlay.mjpg', 2);
    assert.equal(parts.length, 2);
    assert.equal(parts[0].headers['x-frame-size'], '1280x960');
    const { status: running } = await statusWhen(server, (t) => t.fps > 0, 'fps > 0');
    assert.ok(running.fps > 0);
  });

  it("changes the cameras' exposure, gain and frame rate live, and only those", async () => {
    const schema = await (await fetch(`${server.baseUrl}/api/v1/params/schema`)).json();
    const source = schema.properties.source.properties;
    assert.equal(source.exposure_us['x-effect'], 'live');
    assert.equal(source.fps.maximum, 200, "the cameras' fps, not the dive's");
    assert.equal(source.left_camera.readOnly, true);
    assert.equal(source.haze, undefined);
    const token = readFileSync(path.join(folder, 'pilot.token'), 'utf8').trim();
    const patch = (body) => fetch(`${server.baseUrl}/api/v1/params`, {
      method: 'PATCH', body: JSON.stringify(body),
      headers: { 'content-type': 'application/merge-patch+json', authorization: `Bearer ${token}` },
    });
    const accepted = await patch({ source: { exposure_us: 20000, gain: 4, fps: 25 } });
    assert.equal(accepted.status, 200, await accepted.clone().text());
    const params = await (await fetch(`${server.baseUrl}/api/v1/params`)).json();
    assert.equal(params.source.exposure_us, 20000);
    assert.equal(params.source.gain, 4);
    assert.equal(params.source.fps, 25);
    const unknown = await patch({ source: { haze: 0.2 } });
    assert.equal(unknown.status, 422);
    const readOnly = await patch({ source: { left_camera: '127.0.0.9' } });
    assert.equal(readOnly.status, 422);
    const { problems } = (await readOnly.json()).error;
    assert.equal(problems[0].path, '/source/left_camera');
    assert.equal((await patch({ source: { fps: 30 } })).status, 200);
    await statusWhen(server, stereoOk, 'stereo ok after the changes');
  });

  it('names a killed camera, goes NO SIGNAL, and comes back when it is restarted', async () => {
    await statusWhen(server, stereoOk, 'stereo ok before the kill');
    const limitMs = (await status(server)).fresh.stereo_limit_ms;
    const killedAt = Date.now();
    await right.kill();
    const named = await statusWhen(
        server, (s) => s.inputs.stereo.state !== 'ok' && /right camera/.test(s.inputs.stereo.reason) &&
            /127\.0\.0\.2/.test(s.inputs.stereo.reason),
        'the right camera named', limitMs + 3000);
    const stale = await statusWhen(server, (s) => s.fresh.stereo === false, 'stereo stale',
                                   limitMs + 3000);
    const staleMs = stale.atMs - killedAt;
    assert.ok(staleMs <= limitMs + 1500, `NO SIGNAL after ${staleMs} ms (limit ${limitMs} ms)`);
    assert.ok(['timed out', 'no device'].includes(named.status.inputs.stereo.state));
    assert.equal(stale.status.inputs.stereo.channels[0].ok, true, 'the left camera still runs');

    const restartedAt = Date.now();
    right = fakeCamera('127.0.0.2', 'ROVR');
    const back = await statusWhen(server, stereoOk, 'frames again', 20000);
    const { parts } = await readMjpegParts(server.host, server.port, '/stream/overlay.mjpg', 1);
    assert.equal(parts.length, 1);
    console.log(`gige figures: camera killed -> status names it after ${
        named.atMs - killedAt} ms, NO SIGNAL (fresh.stereo false) after ${staleMs} ms ` +
        `(staleness limit ${limitMs} ms); camera restarted -> fresh frames after ${
        back.atMs - restartedAt} ms, no server restart`);
  });
});
