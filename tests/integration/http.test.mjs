// The real rovdepth binary over HTTP: status, overlay MJPEG, snapshots, errors, path traversal,
// the glass-to-browser latency of the stream, and the nearest-surface distance against the
// synthetic dive's exact geometry at the pose the server reports.

import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import jpeg from 'jpeg-js';
import { PNG } from 'pngjs';

import Ajv2020 from 'ajv/dist/2020.js';
import { spawn } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';

import { startServer } from './server.mjs';
import { percentile, rawGet, readMjpegParts, unixNowMs } from './http_client.mjs';

const WIDTH = 1280;
const HEIGHT = 960;
// The configuration the server runs (server.mjs passes ROVDEPTH_CONFIG on, else the default).
const CONFIG_PATH = process.env.ROVDEPTH_CONFIG ??
    fileURLToPath(new URL('../../config/synthetic-dive.json', import.meta.url));
const CONFIG = JSON.parse(readFileSync(CONFIG_PATH, 'utf8'));

let server;
before(async () => { server = await startServer(); });
after(async () => { await server?.stop(); });

// Polls the status document until the pipeline has made a few frames (so that rates and
// latency percentiles exist), or fails after `timeoutMs`.
async function statusAfterFrames(timeoutMs = 60000) {
  const deadline = Date.now() + timeoutMs;
  let status;
  while (Date.now() < deadline) {
    const response = await fetch(`${server.baseUrl}/api/v1/status`);
    status = await response.json();
    if ((status.frame?.sequence ?? 0) >= 3 && status.latency_ms?.p95 !== undefined) return status;
    await new Promise((resolve) => setTimeout(resolve, 100));
  }
  assert.fail(`no frame within ${timeoutMs} ms: ${JSON.stringify(status)}`);
}

function assertErrorEnvelope(response, body, status, code) {
  assert.equal(response.status, status);
  assert.match(response.headers.get?.('content-type') ?? response.headers['content-type'],
               /^application\/json/);
  assert.equal(body.error.status, status);
  assert.equal(body.error.code, code);
  assert.equal(typeof body.error.message, 'string');
}

describe('status', () => {
  it('reports source, matcher, frame, rates, arm pose and freshness', async () => {
    const response = await fetch(`${server.baseUrl}/api/v1/status`);
    assert.equal(response.status, 200);
    assert.match(response.headers.get('content-type'), /^application\/json/);
    assert.equal(response.headers.get('access-control-allow-origin'), '*');
    const status = await statusAfterFrames();
    assert.equal(typeof status.source, 'string');
    assert.ok(status.source.length > 0);
    assert.equal(typeof status.matcher, 'string');
    assert.equal(status.frame.width, WIDTH);
    assert.equal(status.frame.height, HEIGHT);
    assert.equal(typeof status.fps, 'number');
    // Frames are made, and no faster than the camera delivers them (the dive's source.fps).
    assert.ok(status.fps > 0.5 && status.fps <= CONFIG.source.fps * 1.05,
              `fps ${status.fps} with a ${CONFIG.source.fps} fps camera`);
    for (const key of ['last', 'p50', 'p95']) assert.equal(typeof status.latency_ms[key], 'number');
    assert.ok(Object.keys(status.drops).length > 0, 'drops per stage');
    for (const [stage, count] of Object.entries(status.drops)) {
      assert.ok(Number.isInteger(count) && count >= 0, `drops.${stage} = ${count}`);
    }
    assert.equal(status.joints_deg.length, 5);
    for (const q of status.joints_deg) assert.ok(Number.isFinite(q), `joint ${q}`);
    assert.equal(status.tool_in_base.position_mm.length, 3);
    assert.equal(status.tool_in_base.rotation.length, 3);
    for (const row of status.tool_in_base.rotation) assert.equal(row.length, 3);
    // The dive has surfaces in view everywhere below the horizon: there is always a reading
    // (its value is checked against the ground truth below).
    assert.equal(typeof status.nearest_surface_mm, 'number');
    assert.equal(typeof status.fresh.stereo, 'boolean');
    assert.equal(typeof status.fresh.arm, 'boolean');
  });
});

describe('status document', () => {
  it('validates against shared/status.schema.json (what the page and scripts rely on)', async () => {
    const schemaPath = fileURLToPath(new URL('../../shared/status.schema.json', import.meta.url));
    const validate = new Ajv2020({ strict: true, allErrors: true })
                         .compile(JSON.parse(readFileSync(schemaPath, 'utf8')));
    const status = await statusAfterFrames();
    assert.ok(validate(status), JSON.stringify(validate.errors, null, 1));
  });
});

describe('overlay stream', () => {
  it('sends decodable 1280x960 JPEG parts with increasing timestamps; prints latency', async (t) => {
    // 22 parts: the p95 of the 20 live ones is the second largest, so one scheduler hiccup of a
    // loaded machine is not the figure; two slow parts in 20 are.
    const count = 22;
    const { responseHeaders, parts } = await readMjpegParts(
        server.host, server.port, '/stream/overlay.mjpg', count, { timeoutMs: 90000 });
    assert.match(responseHeaders['content-type'], /^multipart\/x-mixed-replace;\s*boundary=/);
    let previousTimestamp = 0;
    let previousSequence = -1;
    const latencies = [];
    parts.forEach((part, i) => {
      assert.equal(part.headers['content-type'], 'image/jpeg');
      assert.equal(Number(part.headers['content-length']), part.body.length);
      const stamp = part.headers['x-timestamp'];
      assert.match(stamp, /^\d+\.\d{6}$/, `part ${i} X-Timestamp ${stamp}`);
      const seconds = Number(stamp);
      // Capture time of the stereo pair: the overlay of one pair may be redrawn (a newer arm
      // pose) under a new sequence number, so equal timestamps are allowed, going back is not.
      assert.ok(seconds >= previousTimestamp, `timestamps never go back (part ${i})`);
      previousTimestamp = seconds;
      const sequence = Number(part.headers['x-frame-sequence']);
      assert.ok(sequence > previousSequence, `sequences increase at part ${i}`);
      previousSequence = sequence;
      // The first parts may be frames made before we connected; measure the live ones.
      if (i >= 2) latencies.push(part.receivedMs - seconds * 1000);
    });
    // Decoding all of them takes a while in JavaScript: every one must decode all the same.
    for (const [i, part] of parts.entries()) {
      const image = jpeg.decode(part.body, { useTArray: true, formatAsRGBA: false });
      assert.equal(image.width, WIDTH, `part ${i} width`);
      assert.equal(image.height, HEIGHT, `part ${i} height`);
    }
    assert.ok(Number(parts.at(-1).headers['x-timestamp']) >
              Number(parts[0].headers['x-timestamp']), 'timestamps advance over the parts');
    const p50 = percentile(latencies, 50);
    const p95 = percentile(latencies, 95);
    const note = `glass-to-browser latency over ${latencies.length} parts: ` +
                 `p50 ${p50.toFixed(1)} ms, p95 ${p95.toFixed(1)} ms`;
    t.diagnostic(note);
    console.log(note);
    // The README measures p95 232 ms on two cores (12 fps camera, ~150 ms of work per frame).
    // 1 s leaves room for a loaded CI machine (ctest -j2 beside another suite) but not for
    // frames queuing anywhere: latest-value hand-offs keep it at a few frame times.
    assert.ok(p50 > 0 && p95 < 1000, note);
  });

  it('answers HEAD with the stream headers only', async () => {
    const response = await rawGet(server.host, server.port, '/stream/overlay.mjpg',
                                  { method: 'HEAD' });
    assert.equal(response.status, 200);
    assert.match(response.headers['content-type'], /^multipart\/x-mixed-replace/);
    assert.equal(response.body.length, 0);
  });
});

// Runs tests/integration/dive_truth_main.cpp on the poses: resolves one result per pose.
function diveTruth(jointsDeg) {
  const binary = process.env.DIVE_TRUTH_BIN;
  assert.ok(binary, 'DIVE_TRUTH_BIN must name the integration_dive_truth binary');
  return new Promise((resolve, reject) => {
    const child = spawn(binary, [CONFIG_PATH], { stdio: ['pipe', 'pipe', 'pipe'] });
    let stdout = '';
    let stderr = '';
    child.stdout.on('data', (chunk) => { stdout += chunk; });
    child.stderr.on('data', (chunk) => { stderr += chunk; });
    child.on('error', reject);
    child.on('exit', (code) => {
      if (code !== 0) reject(new Error(`integration_dive_truth exited ${code}\n${stderr}`));
      else resolve(stdout.trim().split('\n').map((line) => JSON.parse(line)));
    });
    child.stdin.end(jointsDeg.map((q) => q.join(' ')).join('\n') + '\n');
  });
}

describe('nearest surface', () => {
  it('is the dive\'s exact nearest distance at the reported pose, to a fraction of a pixel',
     async (t) => {
    // Statuses of distinct frames with current inputs; each carries the joint values used for
    // its frame and that frame's reading (one snapshot of the pipeline).
    const samples = [];
    let lastSequence = -1;
    const deadline = Date.now() + 60000;
    while (samples.length < 6 && Date.now() < deadline) {
      const status = await statusAfterFrames();
      if (status.frame.sequence !== lastSequence && status.fresh.stereo && status.fresh.arm &&
          Array.isArray(status.joints_deg)) {
        lastSequence = status.frame.sequence;
        samples.push(status);
      }
      await new Promise((resolve) => setTimeout(resolve, 400));
    }
    assert.equal(samples.length, 6, 'six frames with current inputs within 60 s');
    const truths = await diveTruth(samples.map((status) => status.joints_deg));
    assert.equal(truths.length, samples.length);
    // The reading is an order statistic (the closest_pixels-th smallest distance), so it is off
    // by no more than the distance errors of the pixels around that rank; those lie within
    // truth of the tip, at camera depth <= deepest_mm, where a disparity error dd moves a
    // distance by at most Z^2 dd / (f B). ELAS's per-pixel depth RMSE on this dive is ~0.26 px
    // at 0.75-1 m (4.1 mm, server/stereo/README.md), and the rank averages over many pixels:
    // allowed 0.3 px, plus 1 mm for the status's rounding and the encoder quantisation of the
    // joints; ~5.6 mm with the tool near the amphora, 1 m from the camera (measured: within
    // 2.3 mm). A distance from the camera or the base frame instead of the tool tip is off by
    // hundreds of millimetres; one computed with the wrong arm pose, by what the tip moved.
    const errors = [];
    samples.forEach((status, i) => {
      const { truth_mm: truth, deepest_mm: deepest, focal_px: f, baseline_mm: b } = truths[i];
      assert.equal(typeof truth, 'number', `no ground-truth reading at ${status.joints_deg}`);
      const tolerance = (deepest * deepest * 0.3) / (f * b) + 1;
      const error = status.nearest_surface_mm - truth;
      errors.push(`${error.toFixed(1)} (of ${truth.toFixed(1)}, allowed ${tolerance.toFixed(1)})`);
      assert.ok(Math.abs(error) <= tolerance,
                `frame ${status.frame.sequence} at joints ${status.joints_deg} deg: server ` +
                `${status.nearest_surface_mm} mm, ground truth ${truth.toFixed(1)} mm, ` +
                `allowed +-${tolerance.toFixed(1)} mm`);
    });
    t.diagnostic(`nearest-surface error [mm]: ${errors.join(', ')}`);
    console.log(`nearest-surface error [mm]: ${errors.join(', ')}`);
  });
});

describe('snapshots', () => {
  it('overlay.jpg is the latest overlay frame', async () => {
    const before = unixNowMs();
    const response = await fetch(`${server.baseUrl}/api/v1/snapshot/overlay.jpg`);
    assert.equal(response.status, 200);
    assert.equal(response.headers.get('content-type'), 'image/jpeg');
    assert.equal(response.headers.get('cache-control'), 'no-store');
    const stamp = response.headers.get('x-timestamp');
    assert.match(stamp, /^\d+\.\d{6}$/);
    assert.ok(Math.abs(Number(stamp) * 1000 - before) < 60000, `X-Timestamp ${stamp} is recent`);
    const image = jpeg.decode(Buffer.from(await response.arrayBuffer()), { useTArray: true });
    assert.equal(image.width, WIDTH);
    assert.equal(image.height, HEIGHT);
  });

  it('distance.png is a 16-bit 1280x960 map in millimetres with data', async () => {
    const response = await fetch(`${server.baseUrl}/api/v1/snapshot/distance.png`);
    assert.equal(response.status, 200);
    assert.equal(response.headers.get('content-type'), 'image/png');
    assert.equal(response.headers.get('cache-control'), 'no-store');
    assert.match(response.headers.get('x-timestamp'), /^\d+\.\d{6}$/);
    const png = PNG.sync.read(Buffer.from(await response.arrayBuffer()), { skipRescale: true });
    assert.equal(png.depth, 16);
    assert.equal(png.width, WIDTH);
    assert.equal(png.height, HEIGHT);
    let valid = 0;
    let maximum = 0;
    for (let i = 0; i < png.width * png.height; i++) {
      const millimetres = png.data[i * 4];
      if (millimetres > 0) valid++;
      if (millimetres > maximum) maximum = millimetres;
    }
    assert.ok(valid > 0, 'some pixels carry a distance');
    assert.ok(maximum > 100, `largest distance ${maximum} mm`);
  });
});

describe('errors', () => {
  for (const path of ['/nope', '/api/v1/nope', '/stream/nope.mjpg', '/shared/nope.json']) {
    it(`404 with the JSON envelope for ${path}`, async () => {
      const response = await fetch(`${server.baseUrl}${path}`);
      assertErrorEnvelope(response, await response.json(), 404, 'not_found');
    });
  }

  it('405 with Allow for a method the route does not take', async () => {
    const response = await fetch(`${server.baseUrl}/api/v1/status`, { method: 'DELETE' });
    assertErrorEnvelope(response, await response.json(), 405, 'method_not_allowed');
    assert.equal(response.headers.get('allow'), 'GET, HEAD');
  });

  it('414 for a very long URL', async () => {
    const response = await fetch(`${server.baseUrl}/${'a'.repeat(3000)}`);
    assertErrorEnvelope(response, await response.json(), 414, 'uri_too_long');
  });

  it('serves the shared folder read-only', async () => {
    const response = await fetch(`${server.baseUrl}/shared/status.example.json`);
    assert.equal(response.status, 200);
    assert.equal(response.headers.get('content-type'), 'application/json');
    assert.equal(typeof (await response.json()).source, 'string');
    const put = await fetch(`${server.baseUrl}/shared/status.example.json`,
                            { method: 'PUT', body: '{}' });
    assert.equal(put.status, 405);
  });
});

describe('path traversal', () => {
  // Sent byte for byte (fetch would normalise them). Outside the served folders lie the
  // repository's CMakeLists.txt and the system's /etc/passwd.
  const attempts = [
    '/../CMakeLists.txt', '/../../../../../etc/passwd', '/%2e%2e/CMakeLists.txt',
    '/%2e%2e/%2e%2e/%2e%2e/etc/passwd', '/..%2fCMakeLists.txt', '/..%2f', '/%2e%2e/',
    '//etc/passwd', '/web/../../CMakeLists.txt', '/web/../../', '/shared/../CMakeLists.txt',
    '/shared/%2e%2e/CMakeLists.txt', '/shared/..%2f..%2fCMakeLists.txt',
    '/..%5cCMakeLists.txt', '/..\\CMakeLists.txt', '/%252e%252e/CMakeLists.txt',
    '/shared/../../etc/passwd',
  ];
  let rootPage;
  before(async () => { rootPage = await rawGet(server.host, server.port, '/'); });

  for (const path of attempts) {
    it(`refuses ${path}`, async () => {
      let response;
      try {
        response = await rawGet(server.host, server.port, path);
      } catch (error) {
        return;  // the connection was refused or closed: nothing leaked
      }
      const text = response.body.toString('latin1');
      assert.ok(!text.includes('cmake_minimum_required'), 'leaked CMakeLists.txt');
      assert.ok(!/root:.*:0:0:/.test(text), 'leaked /etc/passwd');
      if (response.status === 200) {
        // libwebsockets collapses dot segments above "/" to "/": only the page itself.
        assert.deepEqual(response.body, rootPage.body);
      } else {
        assert.ok([400, 404].includes(response.status), `status ${response.status}`);
      }
    });
  }
});
