// The 3-D view's decisions under node (web/lib/cloud_view.js): header reading, colouring,
// frame choice, the scene model drawn from telemetry or the cloud header, preset views, the
// frustum, back-off and rates. The DOM and WebGL parts are covered by dashboard_cloud.test.mjs.
import assert from 'node:assert/strict';
import test from 'node:test';
import {deflateSync} from 'node:zlib';

import {decodeCloud} from '../../shared/cloud.mjs';
import {colourAt, DEFAULT_STOPS} from '../../web/colormap.js';
import {
  capacityFor, cloudBounds, cloudControlMessage, cloudSocketUrl, colourTable, describeRefusal,
  fillDistanceColours, formatBytesPerSecond, formatCount, formatRate, frustumCorners, grownCapacity,
  nextBackoffMs, overlayRange, pickFrame, presetView, readCloudHeader, sceneModel,
} from '../../web/lib/cloud_view.js';
import {RateCounter} from '../../web/lib/rate_counter.js';

const IDENTITY = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
const translation = (x, y, z) => [1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, z, 0, 0, 0, 1];
const near = (a, b, eps = 1e-9) => Math.abs(a - b) <= eps;
const nearVector = (a, b, eps = 1e-6) => {
  assert.equal(a.length, b.length);
  a.forEach((v, i) => assert.ok(near(v, b[i], eps), `[${i}] ${v} ≠ ${b[i]} (${a} vs ${b})`));
};

// A camera 100 mm above the base's origin along -z, looking along base +x, image y along base
// +z (down): x_C = -y_B, y_C = +z_B, z_C = +x_B.
const BASE_FROM_CAMERA = [0, 0, 1, 0, -1, 0, 0, 0, 0, 1, 0, -100, 0, 0, 0, 1];

/**
 * A version-1 cloud message of two points on the first row of a 2×1 grid (shared/cloud.md),
 * encoded by hand: codes 500 and 510 at a 1 mm step, one colour block of 2×2 cells.
 */
function twoPointCloud({sequence = 42, baseFromTool = translation(0, 0, 0), rgb = [200, 100, 50]} = {}) {
  const zigzag = (r) => (r << 1) ^ (r >> 31);
  const mask = [0b11];
  const e0 = zigzag(500 - 0), e1 = zigzag(510 - 500);
  const raw = Uint8Array.from([...mask, e0 & 255, e1 & 255, e0 >> 8, e1 >> 8, ...rgb]);
  const payload = deflateSync(raw);
  const header = new ArrayBuffer(400);
  const view = new DataView(header);
  [..."RDC1"].forEach((c, i) => view.setUint8(i, c.charCodeAt(0)));
  view.setUint16(4, 1, true);
  view.setUint16(6, 400, true);
  view.setBigUint64(8, BigInt(sequence), true);
  view.setBigInt64(16, 1700000000000000n, true);
  view.setUint32(24, 2, true);
  view.setUint16(28, 2, true);
  view.setUint16(30, 1, true);
  view.setUint16(32, 1, true);
  view.setUint8(34, 8);
  view.setUint8(35, 2);
  view.setFloat32(36, 1, true);
  view.setFloat64(40, 700, true);
  view.setFloat64(48, 1, true);
  view.setFloat64(56, 0.5, true);
  [1, 0, 0, 0, 1, 0, 0, 0, 1].forEach((v, i) => view.setFloat64(64 + 8 * i, v, true));
  BASE_FROM_CAMERA.forEach((v, i) => view.setFloat64(136 + 8 * i, v, true));
  baseFromTool.forEach((v, i) => view.setFloat64(264 + 8 * i, v, true));
  view.setUint32(392, payload.length, true);
  view.setUint32(396, raw.length, true);
  const message = new Uint8Array(400 + payload.length);
  message.set(new Uint8Array(header), 0);
  message.set(payload, 400);
  return message;
}

test('the control message asks for thin or full', () => {
  assert.deepEqual(JSON.parse(cloudControlMessage(true)), {mode: 'thin'});
  assert.deepEqual(JSON.parse(cloudControlMessage(false)), {mode: 'full'});
});

test('reconnects back off from 0.5 s, doubling, to at most 10 s', () => {
  const delays = [];
  let delay = null;
  for (let i = 0; i < 8; i++) delays.push(delay = nextBackoffMs(delay));
  assert.deepEqual(delays, [500, 1000, 2000, 4000, 8000, 10000, 10000, 10000]);
});

test('the socket URL sits beside the page, ws for http and wss for https', () => {
  assert.equal(cloudSocketUrl('http://127.0.0.1:8080/?layout=control'), 'ws://127.0.0.1:8080/ws/v1/cloud');
  assert.equal(cloudSocketUrl('https://van.local/rov/index.html#x'), 'wss://van.local/rov/ws/v1/cloud');
});

test('a refused upgrade is told apart by the status probe', () => {
  assert.equal(describeRefusal({ok: false, status: 401}).state, 'signin');
  assert.match(describeRefusal({ok: false, status: 401}).text, /Sign in needed/);
  assert.equal(describeRefusal({ok: false, status: 403}).state, 'refused');
  assert.equal(describeRefusal({ok: true, status: 200}).state, 'refused');
  assert.equal(describeRefusal({ok: false, status: 0, error: 'refused'}).state, 'lost');
  assert.equal(describeRefusal(undefined).state, 'lost');
});

test('the header gives the grid, intrinsics and frames the decoder agrees with', async () => {
  const message = twoPointCloud({baseFromTool: translation(10, 20, 30)});
  const header = readCloudHeader(message);
  assert.equal(header.sequence, 42);
  assert.equal(header.count, 2);
  assert.equal(header.gridWidth, 2);
  assert.equal(header.gridHeight, 1);
  assert.equal(header.decimation, 1);
  assert.equal(header.fPx, 700);
  assert.equal(header.cxPx, 1);
  assert.equal(header.cyPx, 0.5);
  assert.deepEqual(header.cameraFromRectified, [1, 0, 0, 0, 1, 0, 0, 0, 1]);
  assert.deepEqual(header.baseFromCamera, BASE_FROM_CAMERA);
  assert.deepEqual(header.baseFromTool, translation(10, 20, 30));
  assert.equal(capacityFor(header), 2);
  const cloud = await decodeCloud(message);
  assert.equal(cloud.count, header.count);
  assert.equal(cloud.sequence, header.sequence);
  assert.deepEqual(Array.from(cloud.baseFromCamera), header.baseFromCamera);
  // Point 0 at pixel (0, 0), depth 500: x = (0 - 1)·500/700.
  nearVector(Array.from(cloud.positionsMm.subarray(0, 3)), [-500 / 700, -0.5 * 500 / 700, 500], 1e-3);
});

test('a message that is not a cloud is refused with what was expected', () => {
  assert.throws(() => readCloudHeader(new Uint8Array(10)), /at least 400 bytes, this one 10/);
  const message = twoPointCloud();
  message[0] = 'X'.charCodeAt(0);
  assert.throws(() => readCloudHeader(message), /magic "XDC1", expected "RDC1"/);
});

test('the buffer grows only when a cloud needs more points than it holds', () => {
  assert.equal(grownCapacity(0, 76800), 76800);
  assert.equal(grownCapacity(1228800, 76800), 1228800);
  assert.equal(grownCapacity(76800, 1228800), 1228800);
});

test('distances take the overlay map: min the first stop, max the last, clamped beyond', () => {
  const table = colourTable(DEFAULT_STOPS, colourAt);
  assert.equal(table.length, 3 * 1024);
  const distances = Float32Array.from([100, 1500, 800, 50, 9000, 450]);
  const out = new Uint8Array(3 * distances.length);
  fillDistanceColours(out, distances, distances.length, 100, 1500, table);
  const colour = (i) => Array.from(out.subarray(3 * i, 3 * i + 3));
  assert.deepEqual(colour(0), [255, 0, 0]);   // min: red
  assert.deepEqual(colour(1), [0, 0, 255]);   // max: blue
  const close = (i, rgb) => colour(i).forEach((c, k) => assert.ok(Math.abs(c - rgb[k]) <= 1, `${colour(i)} vs ${rgb}`));
  close(2, [0, 255, 0]);                      // halfway: green (within the table's step)
  assert.deepEqual(colour(3), [255, 0, 0]);   // nearer than min
  assert.deepEqual(colour(4), [0, 0, 255]);   // farther than max
  close(5, [255, 255, 0]);                    // a quarter: yellow
  // Only `count` points are written.
  const partial = new Uint8Array(6).fill(7);
  fillDistanceColours(partial, distances, 1, 100, 1500, table);
  assert.deepEqual(Array.from(partial), [255, 0, 0, 7, 7, 7]);
});

test('the overlay range comes from the parameters, else a default that says so', () => {
  assert.deepEqual(overlayRange({overlay: {min_distance_mm: 50, max_distance_mm: 900, colormap: 'colour-blind-safe'}}),
                   {minMm: 50, maxMm: 900, map: 'colour-blind-safe', error: null});
  const fallback = overlayRange(null);
  assert.equal(fallback.minMm, 100);
  assert.equal(fallback.maxMm, 1500);
  assert.match(fallback.error, /overlay range unknown/);
  assert.match(overlayRange({overlay: {min_distance_mm: 900, max_distance_mm: 50}}).error, /unknown/);
});

test('the telemetry of the cloud\'s own frame is preferred to the latest', () => {
  const kept = new Map([[41, {sequence: 41}], [42, {sequence: 42}]]);
  const bySequence = (s) => kept.get(s) ?? null;
  assert.deepEqual(pickFrame(41, bySequence, {sequence: 43}), {frame: {sequence: 41}, matched: true});
  assert.deepEqual(pickFrame(7, bySequence, {sequence: 43}), {frame: {sequence: 43}, matched: false});
  assert.deepEqual(pickFrame(7, null, null), {frame: null, matched: false});
});

const HEADER = readCloudHeader(twoPointCloud({baseFromTool: translation(300, 0, 0)}));

test('without arm and camera in telemetry: tool tip and camera from the cloud header, said so', () => {
  const frame = {sequence: 42, nearest_surface: {distance_mm: 200, pixel: [0, 0], point_in_camera_mm: [0, 0, 500]}};
  const model = sceneModel({header: HEADER, frame, matched: true});
  assert.equal(model.source, 'cloud header');
  assert.match(model.note, /from the cloud header/);
  assert.deepEqual(model.links, []);
  assert.deepEqual(model.toolTip, [300, 0, 0]);
  assert.deepEqual(model.baseFromCamera, BASE_FROM_CAMERA);
  // (0, 0, 500) in {C} is 500 mm along base +x from the camera at (0, 0, -100).
  nearVector(model.nearest.point, [500, 0, -100]);
  assert.ok(near(model.nearest.lengthMm, Math.hypot(200, 100)));
  assert.equal(model.nearest.distanceMm, 200);
  assert.equal(model.intrinsics.source, 'cloud header');
  assert.equal(model.intrinsics.widthPx, 2);
});

test('with arm and camera in telemetry: the chain\'s origins, the tool frame and its camera', () => {
  const names = ['base', 'link1', 'link2', 'link3', 'link4', 'tilt_b', 'tilt_c', 'link5', 'tool'];
  const frames = names.map((name, i) => ({name, base_from_frame: translation(50 * i, 10, 0)}));
  const camera = {base_from_camera: translation(0, 0, -200), camera_from_rectified: [1, 0, 0, 0, 1, 0, 0, 0, 1],
                  f_px: 700, cx_px: 640, cy_px: 480, width_px: 1280, height_px: 960};
  const frame = {sequence: 9, arm: {frames}, camera,
                 nearest_surface: {distance_mm: 80, pixel: [3, 4], point_in_camera_mm: [400, 10, 200]}};
  const model = sceneModel({header: HEADER, frame, matched: true});
  assert.equal(model.source, 'telemetry');
  assert.equal(model.note, null);
  assert.equal(model.links.length, 9);
  assert.deepEqual(model.links[0], [0, 10, 0]);
  assert.deepEqual(model.toolTip, [400, 10, 0]);
  assert.deepEqual(model.linkNames, names);
  assert.deepEqual(model.baseFromCamera, camera.base_from_camera);
  nearVector(model.nearest.point, [400, 10, 0]);
  assert.ok(near(model.nearest.lengthMm, 0));
  assert.equal(model.intrinsics.source, 'telemetry');
  assert.equal(model.intrinsics.heightPx, 960);
});

test('a nearest surface from another frame than the cloud is named; none without telemetry', () => {
  const other = sceneModel({header: HEADER, frame: {sequence: 50, nearest_surface: null}, matched: false});
  assert.match(other.note, /frame 50, the cloud is frame 42/);
  assert.equal(other.nearest, null);
  // Its tool pose then starts the line, so that the line's length is that frame's distance.
  const later = sceneModel({header: HEADER, matched: false, frame: {
    sequence: 51, tool_pose: {base_from_tool: translation(310, 0, 0), position_mm: [310, 0, 0]},
    nearest_surface: {distance_mm: 190, pixel: [0, 0], point_in_camera_mm: [0, 100, 500]}}});
  assert.deepEqual(later.toolTip, [310, 0, 0]);
  assert.ok(near(later.nearest.lengthMm, 190));  // (0, 100, 500) in {C} is (500, 0, 0) in {B}
  const none = sceneModel({header: HEADER, frame: null, matched: false});
  assert.match(none.note, /No telemetry yet/);
  assert.equal(none.nearest, null);
  assert.deepEqual(none.toolTip, [300, 0, 0]);
});

test('the frustum unprojects the image corners like the decoder does', () => {
  const intrinsics = {fPx: 500, cxPx: 320, cyPx: 240, widthPx: 640, heightPx: 480, cameraFromRectified: [1, 0, 0, 0, 1, 0, 0, 0, 1]};
  const {apex, corners} = frustumCorners(intrinsics, 1000);
  assert.deepEqual(apex, [0, 0, 0]);
  nearVector(corners[0], [-640, -480, 1000]);
  nearVector(corners[2], [640, 480, 1000]);
  // A rotated rectification turns the frustum with the points: 90° about z.
  const turned = frustumCorners({...intrinsics, cameraFromRectified: [0, -1, 0, 1, 0, 0, 0, 0, 1]}, 1000);
  nearVector(turned.corners[0], [480, -640, 1000]);
});

test('preset views: the camera\'s own view, from its right side, from above', () => {
  const intrinsics = {fPx: 700, heightPx: 960};
  const focus = [600, 0, 0];
  const camera = presetView('camera', {baseFromCamera: BASE_FROM_CAMERA, intrinsics, focus, radius: 400});
  nearVector(camera.position, [0, 0, -100]);
  nearVector(camera.target, [600, 0, -100]);  // along the optical axis, as deep as the focus
  nearVector(camera.up, [0, 0, -1]);           // the image's up: −y_C
  assert.ok(near(camera.fovDeg, 2 * Math.atan(480 / 700) * 180 / Math.PI));
  const side = presetView('side', {baseFromCamera: BASE_FROM_CAMERA, intrinsics, focus, radius: 400});
  nearVector(side.target, focus);
  nearVector(side.position, [600, -880, 0]);   // x_C = −y_B, 2.2 × radius away
  const top = presetView('top', {baseFromCamera: BASE_FROM_CAMERA, intrinsics, focus, radius: 400});
  assert.ok(near(top.position[2], -880, 1e-6));
  assert.ok(top.position[0] < 600);            // a hair back towards the camera
  assert.throws(() => presetView('front', {baseFromCamera: BASE_FROM_CAMERA}), /unknown preset view "front"/);
});

test('cloud bounds are found in the base frame', () => {
  const positions = Float32Array.from([0, 0, 100, 0, 0, 300]);
  const bounds = cloudBounds(positions, 2, BASE_FROM_CAMERA, 1);
  nearVector(bounds.centre, [200, 0, -100]);
  assert.ok(near(bounds.radius, 100));
  assert.equal(cloudBounds(positions, 0, BASE_FROM_CAMERA), null);
});

test('rates count the last 5 s; numbers are formatted for the pilot', () => {
  const rate = new RateCounter(5000);
  assert.equal(rate.rate(0), 0);
  for (let t = 0; t < 5000; t += 500) rate.add(10000 + t);
  assert.ok(near(rate.rate(14999), 10 / 5, 0.01));
  assert.equal(rate.rate(30000), 0);
  assert.equal(formatCount(1067051), '1 067 051');
  assert.equal(formatCount(undefined), '—');
  assert.equal(formatRate(0.5), '0.5/s');
  assert.equal(formatRate(12.4), '12/s');
  assert.equal(formatBytesPerSecond(425844), '425.8 kB/s');
  assert.equal(formatBytesPerSecond(3.4e6), '3.40 MB/s');
});
