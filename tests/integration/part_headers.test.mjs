// Issue 10: every MJPEG part and snapshot of the real server tells what its frame measured
// (X-Nearest-Surface-mm, X-Nearest-Surface-Pixel in the image's own pixels, X-Frame-Size,
// X-Arm-Offset-ms), and those equal the telemetry message of the same frame (X-Frame-Sequence
// = telemetry "sequence"); the telemetry's arm chain ends at its tool pose and its camera is the
// frame's.

import { after, before, describe, it } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import WebSocket from 'ws';
import { rawGet, readMjpegParts } from './http_client.mjs';
import { startServer } from './server.mjs';

const FRAME_WIDTH = 1280, FRAME_HEIGHT = 960;  // the shipped synthetic dive

// The pixel of a full frame that a `image`-wide copy shows it in (net::ScalePixel).
function scaled(u, frame, image) {
  return Math.min(image - 1, Math.max(0, Math.floor(((u + 0.5) * image) / frame)));
}

// Waits until telemetry has the frames of every part (it may arrive just after the part).
async function telemetryOf(frames, parts, timeoutMs = 5000) {
  const deadline = Date.now() + timeoutMs;
  const want = () => parts.filter((p) => !frames.has(Number(p.headers['x-frame-sequence'])));
  while (want().length > 0 && Date.now() < deadline) await new Promise((r) => setTimeout(r, 50));
  return parts.map((p) => ({ part: p, frame: frames.get(Number(p.headers['x-frame-sequence'])) }))
              .filter((pair) => pair.frame);
}

// The part's headers against its frame's telemetry; `imageWidth` the width of this image.
function expectSameMeasurement(headers, frame, imageWidth, imageHeight) {
  const context = `part ${JSON.stringify(headers)} vs frame ${JSON.stringify(frame.nearest_surface)}`;
  assert.equal(headers['x-frame-size'], `${FRAME_WIDTH}x${FRAME_HEIGHT}`, context);
  assert.equal(frame.camera.width_px, FRAME_WIDTH);
  assert.equal(frame.camera.height_px, FRAME_HEIGHT);
  if (frame.fresh.arm_offset_ms === null) {
    assert.equal(headers['x-arm-offset-ms'], undefined, context);
  } else {
    assert.equal(Number(headers['x-arm-offset-ms']), frame.fresh.arm_offset_ms, context);
  }
  if (frame.nearest_surface === null) {
    assert.equal(headers['x-nearest-surface-mm'], undefined, context);
    assert.equal(headers['x-nearest-surface-pixel'], undefined, context);
    return false;
  }
  assert.equal(Number(headers['x-nearest-surface-mm']), frame.nearest_surface.distance_mm, context);
  const [u, v] = frame.nearest_surface.pixel;
  assert.equal(headers['x-nearest-surface-pixel'],
               `${scaled(u, FRAME_WIDTH, imageWidth)},${scaled(v, FRAME_HEIGHT, imageHeight)}`, context);
  return true;
}

describe('part headers carry the frame\'s measurement', () => {
  let server, stateDir, socket;
  const frames = new Map();  // telemetry "frame" messages by sequence, the newest 200
  before(async () => {
    stateDir = mkdtempSync(path.join(tmpdir(), 'rovdepth-parts-'));
    server = await startServer({ extraArgs: ['--state-dir', stateDir] });
    socket = new WebSocket(`ws://${server.host}:${server.port}/ws/v1/telemetry`);
    socket.on('message', (data, binary) => {
      if (binary) return;
      const message = JSON.parse(data.toString());
      if (message.type !== 'frame') return;
      frames.set(message.sequence, message);
      if (frames.size > 200) frames.delete(frames.keys().next().value);
    });
    await new Promise((resolve, reject) => { socket.on('open', resolve); socket.on('error', reject); });
  });
  after(async () => {
    socket?.close();
    await server?.stop();
    rmSync(stateDir, { recursive: true, force: true });
  });

  it('overlay parts at full size equal their frame\'s telemetry', async () => {
    const { parts } = await readMjpegParts(server.host, server.port, '/stream/overlay.mjpg', 8,
                                           { timeoutMs: 60000 });
    const pairs = await telemetryOf(frames, parts);
    assert.ok(pairs.length >= 4, `only ${pairs.length} of 8 parts had their frame's telemetry`);
    let located = 0;
    for (const { part, frame } of pairs)
      located += expectSameMeasurement(part.headers, frame, FRAME_WIDTH, FRAME_HEIGHT);
    assert.ok(located >= 1, 'no part with a nearest surface: the dive always has one');
  });

  it('a scaled variant gives the pixel in its own pixels, the frame size in the frame\'s', async () => {
    const { parts } = await readMjpegParts(server.host, server.port,
                                           '/stream/overlay.mjpg?width=640&quality=60', 6,
                                           { timeoutMs: 60000 });
    const pairs = await telemetryOf(frames, parts);
    assert.ok(pairs.length >= 3, `only ${pairs.length} of 6 parts had their frame's telemetry`);
    let located = 0;
    for (const { part, frame } of pairs) located += expectSameMeasurement(part.headers, frame, 640, 480);
    assert.ok(located >= 1);
  });

  it('the left and distance videos carry the same headers', async () => {
    for (const stream of ['/stream/left.mjpg', '/stream/distance.mjpg?width=320']) {
      const { parts } = await readMjpegParts(server.host, server.port, stream, 4, { timeoutMs: 60000 });
      const pairs = await telemetryOf(frames, parts);
      assert.ok(pairs.length >= 2, `${stream}: only ${pairs.length} of 4 parts matched`);
      const width = stream.includes('width=320') ? 320 : FRAME_WIDTH;
      for (const { part, frame } of pairs)
        expectSameMeasurement(part.headers, frame, width, (width * FRAME_HEIGHT) / FRAME_WIDTH);
    }
  });

  it('the JPEG and PNG snapshots carry them too', async () => {
    for (const snapshot of ['/api/v1/snapshot/overlay.jpg', '/api/v1/snapshot/distance.png']) {
      const response = await rawGet(server.host, server.port, snapshot, { timeoutMs: 20000 });
      assert.equal(response.status, 200, snapshot);
      const [pair] = await telemetryOf(frames, [{ headers: response.headers }]);
      assert.ok(pair, `${snapshot}: frame ${response.headers['x-frame-sequence']} not in telemetry`);
      expectSameMeasurement(response.headers, pair.frame, FRAME_WIDTH, FRAME_HEIGHT);
    }
  });

  it('telemetry carries the arm chain, ending at the tool pose, and the camera', () => {
    const frame = [...frames.values()].reverse().find((f) => f.arm !== null);
    assert.ok(frame, 'no telemetry frame with an arm');
    const names = frame.arm.frames.map((f) => f.name);
    assert.deepEqual(names, ['base', 'link1', 'link2', 'link3', 'link4', 'tilt_b', 'tilt_c', 'link5', 'tool']);
    assert.deepEqual(frame.arm.frames[0].base_from_frame, [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
    const tool = frame.arm.frames.at(-1).base_from_frame;
    frame.tool_pose.base_from_tool.forEach((value, i) =>
      assert.ok(Math.abs(value - tool[i]) <= 1e-4, `base_from_tool[${i}] ${value} vs ${tool[i]}`));
    // The rotation of camera_from_rectified is orthonormal; the principal point is inside.
    const r = frame.camera.camera_from_rectified;
    for (let i = 0; i < 3; ++i)
      assert.ok(Math.abs(r[3 * i] ** 2 + r[3 * i + 1] ** 2 + r[3 * i + 2] ** 2 - 1) < 1e-5);
    assert.ok(frame.camera.f_px > 0);
    assert.ok(frame.camera.cx_px > 0 && frame.camera.cx_px < FRAME_WIDTH);
    assert.ok(frame.camera.cy_px > 0 && frame.camera.cy_px < FRAME_HEIGHT);
    assert.equal(frame.camera.base_from_camera.length, 16);
  });
});
