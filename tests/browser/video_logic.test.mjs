// The video windows' pure logic under node: the MJPEG parser and reader (web/lib/mjpeg.js) and
// the overlay's decisions (web/stream.js).
import assert from 'node:assert/strict';
import test from 'node:test';

import {boundaryFromContentType, MjpegParser, MjpegReader, partInfo, ReaderState, retryDelayMs, streamUrl,} from '../../web/lib/mjpeg.js';

const enc = new TextEncoder();
const BOUNDARY = 'rovdepthframe';

/** A fake JPEG whose bytes contain CR LF and dashes, as real ones do. */
function fakeJpeg(n, seed) {
  const bytes = new Uint8Array(n);
  for (let i = 0; i < n; i++) bytes[i] = (i * 31 + seed * 7) & 0xff;
  bytes[0] = 0xff;
  bytes[1] = 0xd8;
  if (n > 20) bytes.set(enc.encode('\r\n--rovdepth'), 5);  // almost a delimiter
  return bytes;
}

/** One part as server/net/http_format.cpp writes it. */
function part(bytes, headers, {contentLength = true} = {}) {
  const lines = ['Content-Type: image/jpeg'];
  if (contentLength) lines.push(`Content-Length: ${bytes.length}`);
  for (const [name, value] of Object.entries(headers)) lines.push(`${name}: ${value}`);
  const head = enc.encode(`--${BOUNDARY}\r\n${lines.join('\r\n')}\r\n\r\n`);
  const out = new Uint8Array(head.length + bytes.length + 2);
  out.set(head);
  out.set(bytes, head.length);
  out.set(enc.encode('\r\n'), head.length + bytes.length);
  return out;
}

function concat(...arrays) {
  const out = new Uint8Array(arrays.reduce((n, a) => n + a.length, 0));
  let at = 0;
  for (const a of arrays) {
    out.set(a, at);
    at += a.length;
  }
  return out;
}

const jpegA = fakeJpeg(300, 1);
const jpegB = fakeJpeg(517, 2);
const headersA = {
  'X-Timestamp': '1765960000.123456',
  'X-Frame-Sequence': '41',
  'X-Nearest-Surface-mm': '412.3',
  'X-Nearest-Surface-Pixel': '640,481',
  'X-Frame-Size': '1280x960',
  'X-Arm-Offset-ms': '12.5',
};
const headersB = {'X-Timestamp': '1765960000.223456', 'X-Frame-Sequence': '42'};
const stream = concat(part(jpegA, headersA), part(jpegB, headersB));

test('boundaryFromContentType reads the server\'s header and explains bad ones', () => {
  assert.deepEqual(
      boundaryFromContentType('multipart/x-mixed-replace;boundary=rovdepthframe'),
      {boundary: 'rovdepthframe'});
  assert.deepEqual(
      boundaryFromContentType('multipart/x-mixed-replace; boundary="--a b"'), {boundary: 'a b'});
  assert.match(boundaryFromContentType('image/jpeg').error, /image\/jpeg.*multipart/);
  assert.match(boundaryFromContentType('multipart/x-mixed-replace').error, /no boundary/);
  assert.match(boundaryFromContentType(null).error, /no Content-Type/);
});

test('the parser yields both parts with their headers and bytes, however the stream is cut', () => {
  for (let cut = 1; cut < stream.length; cut++) {
    for (const secondCut of [cut, Math.min(stream.length, cut + 3), stream.length]) {
      const parser = new MjpegParser(BOUNDARY);
      const parts = [
        ...parser.push(stream.subarray(0, cut)),
        ...parser.push(stream.subarray(cut, secondCut)),
        ...parser.push(stream.subarray(secondCut)),
      ];
      assert.equal(parser.error, null, `cut at ${cut}`);
      assert.equal(parts.length, 2, `cut at ${cut}, ${secondCut}`);
      assert.deepEqual(parts[0].bytes, jpegA);
      assert.deepEqual(parts[1].bytes, jpegB);
      assert.equal(parts[0].headers['x-frame-sequence'], '41');
      assert.equal(parts[1].headers['x-frame-sequence'], '42');
    }
  }
});

test('a part with Content-Length is complete before the next boundary arrives', () => {
  const parser = new MjpegParser(BOUNDARY);
  const first = part(jpegA, headersA);
  // Everything up to the part's last JPEG byte: not yet.
  const headLength = first.length - jpegA.length - 2;
  assert.equal(parser.push(first.subarray(0, headLength + jpegA.length - 1)).length, 0);
  // The last byte: the part is there, without waiting for the next frame's delimiter.
  const parts = parser.push(first.subarray(headLength + jpegA.length - 1, headLength + jpegA.length));
  assert.equal(parts.length, 1);
  assert.deepEqual(parts[0].bytes, jpegA);
});

test('byte by byte, with a preamble and parts without Content-Length, then the close', () => {
  const noLength = concat(
      enc.encode('preamble to skip\r\n'), part(jpegA, headersA, {contentLength: false}),
      part(jpegB, headersB, {contentLength: false}), enc.encode(`--${BOUNDARY}--\r\n`));
  const parser = new MjpegParser(BOUNDARY);
  const parts = [];
  for (let i = 0; i < noLength.length; i++) parts.push(...parser.push(noLength.subarray(i, i + 1)));
  assert.equal(parser.error, null);
  assert.equal(parts.length, 2);
  assert.deepEqual(parts[0].bytes, jpegA);
  assert.deepEqual(parts[1].bytes, jpegB);
  assert.equal(parser.state, 'closed');
  assert.deepEqual(parser.push(part(jpegA, headersA)), [], 'nothing after the close');
});

test('partInfo reads every header the server sends and nothing it does not', () => {
  const [a] = new MjpegParser(BOUNDARY).push(part(jpegA, headersA));
  assert.deepEqual(partInfo(a.headers), {
    sequence: 41,
    timestampS: 1765960000.123456,
    nearestMm: 412.3,
    nearestPixel: {u: 640, v: 481},
    frameSize: {width: 1280, height: 960},
    armOffsetMs: 12.5,
  });
  const [b] = new MjpegParser(BOUNDARY).push(part(jpegB, headersB));
  assert.deepEqual(partInfo(b.headers), {
    sequence: 42,
    timestampS: 1765960000.223456,
    nearestMm: null,
    nearestPixel: null,
    frameSize: null,
    armOffsetMs: null,
  });
  const bad = partInfo({
    'x-frame-sequence': '4x',
    'x-nearest-surface-mm': 'NaN',
    'x-nearest-surface-pixel': '12;4',
    'x-frame-size': '0x960',
    'x-arm-offset-ms': '-3',
  });
  assert.deepEqual(
      bad,
      {sequence: null, timestampS: null, nearestMm: null, nearestPixel: null, frameSize: null,
       armOffsetMs: null});
});

test('a broken stream is refused with a message naming what was wrong', () => {
  const cases = [
    [enc.encode('x'.repeat(20000)), /no "--rovdepthframe" boundary in the first 16384 bytes/],
    [enc.encode(`--${BOUNDARY}\r\nContent-Type image/jpeg\r\n\r\n`), /malformed part header line "Content-Type image\/jpeg"/],
    [enc.encode(`--${BOUNDARY}\r\nContent-Length: 12abc\r\n\r\n`), /Content-Length "12abc" is not a whole number/],
    [enc.encode(`--${BOUNDARY}X\r\n`), /after boundary 1: expected a line break/],
    [concat(enc.encode(`--${BOUNDARY}\r\n`), enc.encode('A: b\r\n'.repeat(4000))), /headers are longer than 16384 bytes/],
  ];
  for (const [bytes, message] of cases) {
    const parser = new MjpegParser(BOUNDARY);
    assert.deepEqual(parser.push(bytes), []);
    assert.match(parser.error ?? 'no error', message);
    assert.deepEqual(parser.push(part(jpegA, headersA)), [], 'no parts after an error');
  }
});

test('a huge part is refused, by its Content-Length or by its size without one', () => {
  const declared = new MjpegParser(BOUNDARY, {maxPartBytes: 1000});
  assert.deepEqual(
      declared.push(enc.encode(`--${BOUNDARY}\r\nContent-Length: 1001\r\n\r\n`)), []);
  assert.match(declared.error, /part 1 is 1001 bytes; at most 1000 are accepted/);

  const undeclared = new MjpegParser(BOUNDARY, {maxPartBytes: 1000});
  undeclared.push(enc.encode(`--${BOUNDARY}\r\nContent-Type: image/jpeg\r\n\r\n`));
  for (let i = 0; i < 5 && !undeclared.error; i++) undeclared.push(new Uint8Array(300));
  assert.match(undeclared.error, /part 1 is longer than 1000 bytes without a boundary/);
  // Exactly at the limit is accepted.
  const atLimit = new MjpegParser(BOUNDARY, {maxPartBytes: jpegB.length});
  assert.equal(atLimit.push(part(jpegB, headersB)).length, 1);
});

test('the back-off doubles from 0.5 s to 10 s; the thin link asks for fewer, smaller frames', () => {
  assert.deepEqual([1, 2, 3, 4, 5, 6, 7, 30].map(retryDelayMs), [500, 1000, 2000, 4000, 8000, 10000, 10000, 10000]);
  assert.equal(streamUrl('stream/overlay.mjpg', {thin: false}), 'stream/overlay.mjpg');
  assert.equal(
      streamUrl('stream/left.mjpg', {thin: true}), 'stream/left.mjpg?fps=2&width=640&quality=50');
});

// --- MjpegReader with a scripted fetch and decoder ---------------------------------------

/** A Response streaming `chunks` (pushed by the test through the returned controller). */
function streamingResponse(status = 200, contentType = `multipart/x-mixed-replace;boundary=${BOUNDARY}`) {
  let controller;
  const body = new ReadableStream({start: (c) => (controller = c)});
  return {response: new Response(status === 200 ? body : '{"error":{"message":"nope"}}', {status, headers: {'Content-Type': contentType}}), controller: () => controller};
}

const tick = (ms = 0) => new Promise((resolve) => setTimeout(resolve, ms));

test('the reader draws the newest complete part only and reports its headers and bytes', async () => {
  const {response, controller} = streamingResponse();
  let releaseDecode;
  const decoded = [];
  const frames = [];
  let bytes = 0;
  const reader = new MjpegReader(null, {
    url: 'stream/overlay.mjpg',
    fetchImpl: async () => response,
    // The first decode is held until the test releases it; the others finish at once.
    decode: async (blob) => {
      const data = new Uint8Array(await blob.arrayBuffer());
      decoded.push(data.length);
      if (decoded.length === 1) await new Promise((resolve) => (releaseDecode = resolve));
      return {width: 4, height: 3, close() {}};
    },
    onFrame: (frame) => frames.push(frame),
    onBytes: (n) => (bytes += n),
  });
  reader.start();
  await tick();
  const jpegC = fakeJpeg(200, 3);
  controller().enqueue(part(jpegA, headersA));
  await tick(5);
  // While the first decodes, two more arrive: only the newest (C) is decoded next.
  controller().enqueue(part(jpegB, headersB));
  controller().enqueue(part(jpegC, {'X-Frame-Sequence': '43'}));
  await tick(5);
  releaseDecode();
  await tick(5);
  assert.deepEqual(decoded, [jpegA.length, jpegC.length]);
  assert.deepEqual(frames.map((f) => f.info.sequence), [41, 43]);
  assert.equal(frames[0].info.nearestMm, 412.3);
  assert.equal(frames[0].bytes, jpegA.length);
  assert.equal(reader.framesDropped, 1);
  assert.equal(bytes, part(jpegA, headersA).length + part(jpegB, headersB).length +
      part(jpegC, {'X-Frame-Sequence': '43'}).length);
  assert.equal(reader.state, ReaderState.LIVE);
  reader.stop();
});

test('a 401 asks for sign-in and is not retried; restart() tries again', async () => {
  let calls = 0;
  const states = [];
  const reader = new MjpegReader(null, {
    url: 'stream/overlay.mjpg',
    fetchImpl: async () => {
      calls++;
      return new Response('{"error":{"message":"sign in"}}', {status: 401});
    },
    onState: (state) => states.push(state),
  });
  reader.start();
  await tick(700);  // longer than the first back-off
  assert.equal(calls, 1);
  assert.equal(reader.state, ReaderState.SIGN_IN);
  reader.restart();
  await tick(10);
  assert.equal(calls, 2);
  reader.stop();
});

test('a failed or broken connection is retried after 0.5 s, then 1 s; the reason is kept', async () => {
  const times = [];
  const started = Date.now();
  const reader = new MjpegReader(null, {
    url: 'stream/overlay.mjpg',
    fetchImpl: async () => {
      times.push(Date.now() - started);
      if (times.length === 1) throw new TypeError('Failed to fetch');
      const {response, controller} = streamingResponse();
      setTimeout(() => controller().enqueue(enc.encode('garbage without a boundary'.repeat(1000))), 1);
      return response;
    },
  });
  reader.start();
  await tick(1700);
  const detail = reader.detail;
  reader.stop();
  assert.match(detail, /^broken stream: no "--rovdepthframe" boundary .*; reconnecting in \d\.\d s$/);
  assert.ok(times.length >= 3, `connections at ${times}`);
  assert.ok(times[1] - times[0] >= 450 && times[1] - times[0] < 900, `first wait ${times[1] - times[0]} ms`);
  assert.ok(times[2] - times[1] >= 950 && times[2] - times[1] < 1500, `second wait ${times[2] - times[1]} ms`);
});

test('the detail of a refused stream carries the server\'s message', async () => {
  const reader = new MjpegReader(null, {
    url: 'stream/overlay.mjpg?fps=0',
    fetchImpl: async () => new Response('{"error":{"message":"fps = \\"0\\": expected a number from 0.1 to 60"}}', {status: 400}),
  });
  reader.start();
  await tick(20);
  assert.equal(reader.state, ReaderState.RECONNECTING);
  assert.match(reader.detail, /^HTTP 400: fps = "0": expected a number from 0\.1 to 60; reconnecting in 0\.5 s$/);
  reader.stop();
});

test('a stalled connection (no bytes) is given up and reopened', async () => {
  let calls = 0;
  const reader = new MjpegReader(null, {
    url: 'stream/overlay.mjpg',
    stallMs: 100,
    fetchImpl: async () => {
      calls++;
      return streamingResponse().response;
    },
  });
  reader.start();
  await tick(250);
  assert.equal(calls, 1);
  assert.match(reader.detail, /^no data for 0\.1 s; reconnecting in 0\.5 s$/);
  await tick(500);
  assert.ok(calls >= 2, `${calls} connections`);
  reader.stop();
});

// --- the overlay window's decisions (web/stream.js) ----------------------------------------

import {alarmView, CoalescedSender, dragRange, frameDistance, markerPosition, readoutView, refusalText, snapshotFileName, stepAlpha, stepRange, videoVerdict,} from '../../web/stream.js';
import {RateCounter} from '../../web/lib/rate_counter.js';

const trusted = {trusted: true, title: '', detail: ''};
const live = (extra = {}) => ({readerState: 'live', everDrawn: true, frameAgeMs: 80, stereoLimitMs: 1000, safety: trusted, ...extra});

test('the video says SIGN IN, WAITING, LOST, FROZEN (by arrival time) or the safety banner', () => {
  assert.equal(videoVerdict(live()).kind, 'live');
  assert.deepEqual(videoVerdict(live({readerState: 'signin'})), {kind: 'signin', title: 'SIGN IN', detail: 'to see the video', corner: false});
  assert.equal(videoVerdict(live({safety: {trusted: false, level: 'signin', title: 'SIGN IN'}})).kind, 'signin', 'the status\'s 401 too');
  assert.equal(videoVerdict(live({everDrawn: false, readerState: 'reconnecting', readerDetail: 'x'})).title, 'WAITING FOR VIDEO');
  assert.equal(videoVerdict(live({readerState: 'reconnecting'})).title, 'VIDEO LOST — RECONNECTING');
  const frozen = videoVerdict(live({frameAgeMs: 1001}));
  assert.equal(frozen.title, 'VIDEO FROZEN');
  assert.equal(frozen.detail, 'last frame 1.0 s ago (limit 1.0 s)');
  assert.equal(videoVerdict(live({frameAgeMs: 1000})).kind, 'live', 'at the limit it is still current');
  assert.equal(videoVerdict(live({frameAgeMs: 400, stereoLimitMs: 300})).kind, 'frozen', 'follows the limit');
  const untrusted = videoVerdict(live({safety: {trusted: false, title: 'NO SIGNAL', detail: 'stereo frame 2.3 s old'}}));
  assert.deepEqual(untrusted, {kind: 'untrusted', title: 'NO SIGNAL', detail: 'stereo frame 2.3 s old', corner: true});
  // An unknown safety verdict (null: not yet assessed) does not make the picture untrusted;
  // its age still does.
  assert.equal(videoVerdict(live({safety: null})).kind, 'live');
});

test('the distance is the shown frame\'s: its header, else telemetry of the same sequence', () => {
  const info = {sequence: 41, nearestMm: 412.3, nearestPixel: {u: 10, v: 20}, frameSize: {width: 1280, height: 960}};
  assert.deepEqual(frameDistance(info, null, null), {mm: 412.3, pixel: {u: 10, v: 20}, sequence: 41, source: 'header'});
  const noHeader = {...info, nearestMm: null, nearestPixel: null};
  const telemetry = {sequence: 41, nearest_surface: {distance_mm: 400, pixel: [640, 480]}};
  assert.deepEqual(frameDistance(noHeader, telemetry, {width: 640, height: 480}), {mm: 400, pixel: {u: 320, v: 240}, sequence: 41, source: 'telemetry'});
  // Another frame's telemetry is not this frame's distance.
  assert.deepEqual(frameDistance(noHeader, {...telemetry, sequence: 40}, null), {mm: null, pixel: null, sequence: 41, source: 'none'});
});

test('the readout strikes a number that is not current and names why', () => {
  const shown = readoutView({mm: 412.6, sequence: 41, verdict: videoVerdict(live())});
  assert.deepEqual(shown, {number: '413', unit: 'mm', sequence: 'frame #41', state: 'LIVE', current: true, hasNumber: true});
  const frozen = readoutView({mm: 412.6, sequence: 41, verdict: videoVerdict(live({frameAgeMs: 5000}))});
  assert.equal(frozen.current, false);
  assert.equal(frozen.state, 'NOT CURRENT — video frozen');
  assert.equal(frozen.number, '413', 'the last number stays, struck, so the pilot sees what it was');
  const signin = readoutView({mm: 412.6, sequence: 41, verdict: videoVerdict(live({readerState: 'signin'}))});
  assert.equal(signin.number, '—');
  assert.equal(signin.sequence, '');
  assert.equal(readoutView({mm: null, sequence: 41, verdict: videoVerdict(live())}).state, 'NO READING — too few valid points');
});

test('the proximity alarm sounds only for a current reading under the threshold; 0 is off', () => {
  assert.equal(alarmView({mm: 40, current: true, thresholdMm: 50}).alarm, true);
  assert.equal(alarmView({mm: 40, current: true, thresholdMm: 50}).text, 'PROXIMITY — 40 mm, under 50 mm');
  assert.equal(alarmView({mm: 50, current: true, thresholdMm: 50}).alarm, false);
  assert.equal(alarmView({mm: 40, current: false, thresholdMm: 50}).alarm, false);
  assert.deepEqual(alarmView({mm: 40, current: true, thresholdMm: 0}), {armed: false, alarm: false, text: 'proximity alarm off'});
  assert.equal(alarmView({mm: 40, current: true, thresholdMm: undefined}).armed, false);
});

test('the marker sits on the pixel\'s centre, as fractions of the image', () => {
  assert.deepEqual(markerPosition({u: 639, v: 479}, 1280, 960), {x: 639.5 / 1280, y: 479.5 / 960});
  assert.deepEqual(markerPosition({u: 0, v: 0}, 640, 480), {x: 0.5 / 640, y: 0.5 / 480});
  assert.equal(markerPosition({u: 1280, v: 0}, 1280, 960), null);
  assert.equal(markerPosition({u: 3, v: -1}, 1280, 960), null);
  assert.equal(markerPosition(null, 1280, 960), null);
  assert.equal(markerPosition({u: 3, v: 4}, 0, 960), null);
});

test('keys step alpha by tenths and the range by 10 %, inside the schema\'s bounds', () => {
  assert.equal(stepAlpha(0.55, +1), 0.7);
  assert.equal(stepAlpha(0.55, -1), 0.5);
  assert.equal(stepAlpha(0.95, +1), 1);
  assert.equal(stepAlpha(0.0, -1), 0);
  assert.deepEqual(stepRange({minMm: 100, maxMm: 1500}, 'max', +1), {max_distance_mm: 1650});
  assert.deepEqual(stepRange({minMm: 100, maxMm: 1500}, 'max', -1), {max_distance_mm: 1350});
  assert.deepEqual(stepRange({minMm: 100, maxMm: 1500}, 'min', +1), {min_distance_mm: 110});
  assert.deepEqual(stepRange({minMm: 0, maxMm: 1500}, 'min', +1), {min_distance_mm: 10});
  assert.equal(stepRange({minMm: 0, maxMm: 1500}, 'min', -1), null);
  assert.deepEqual(stepRange({minMm: 100, maxMm: 105}, 'max', -1), {max_distance_mm: 101});
  assert.deepEqual(stepRange({minMm: 100, maxMm: 95000}, 'max', +1), {max_distance_mm: 100000});
  assert.equal(stepRange({minMm: undefined, maxMm: 1500}, 'max', +1), null);
});

test('a dragged legend handle maps along the range the drag began with', () => {
  const start = {minMm: 100, maxMm: 1500};
  assert.deepEqual(dragRange(start, 'max', 0.5), {max_distance_mm: 800});
  assert.deepEqual(dragRange(start, 'max', 2), {max_distance_mm: 2900});
  assert.deepEqual(dragRange(start, 'max', -1), {max_distance_mm: 101});
  assert.deepEqual(dragRange(start, 'min', 0.25), {min_distance_mm: 450});
  assert.deepEqual(dragRange(start, 'min', -1), {min_distance_mm: 0});
  assert.deepEqual(dragRange(start, 'min', 1.5), {min_distance_mm: 1499});
});

test('changes while a PATCH is in flight are coalesced; the final value is always sent', async () => {
  const sent = [];
  const answers = [];
  let release;
  const sender = new CoalescedSender((value) => {
    sent.push(value);
    return new Promise((resolve) => (release = () => resolve({ok: true})));
  }, (result, value) => answers.push(value));
  sender.set(1);
  sender.set(2);
  sender.set(3);
  sender.finish(4);
  assert.deepEqual(sent, [1]);
  release();
  await tick();
  assert.deepEqual(sent, [1, 4], 'the values in between are skipped');
  release();
  await tick();
  sender.finish(4);
  assert.deepEqual(sent, [1, 4], 'the value already sent is not sent again');
  assert.deepEqual(answers, [1, 4]);
});

test('coalesced merge patches of different fields keep each other', async () => {
  const sent = [];
  let release;
  const sender = new CoalescedSender((value) => {
    sent.push(value);
    return new Promise((resolve) => (release = () => resolve({ok: true})));
  }, () => {}, {merge: (a, b) => ({...a, ...b})});
  sender.set({alpha: 0.5});
  sender.set({alpha: 0.6});
  sender.set({min_distance_mm: 120});
  assert.equal(sender.busy, true);
  release();
  await tick();
  assert.deepEqual(sent, [{alpha: 0.5}, {alpha: 0.6, min_distance_mm: 120}]);
  release();
  await tick();
  assert.equal(sender.busy, false);
});

test('a refusal is shown in the server\'s words', () => {
  assert.equal(refusalText({ok: true}), '');
  assert.equal(
      refusalText({ok: false, status: 422, problem: {code: 'invalid', message: '/overlay/alpha: 2 is above the maximum 1', problems: [{path: '/overlay/alpha'}]}}),
      'Refused: /overlay/alpha: 2 is above the maximum 1 (422)');
  assert.equal(
      refusalText({ok: false, status: 422, problem: {code: 'invalid_params', message: 'nothing was changed', problems: [{path: '/overlay/alpha'}]}}),
      'Refused: nothing was changed (/overlay/alpha) (422)');
  assert.equal(refusalText({ok: false, status: 403, problem: {code: 'forbidden', message: 'observers cannot change parameters'}}),
      'Refused: observers cannot change parameters (403)');
  assert.equal(refusalText({ok: false, error: 'server not reachable'}), 'Not sent: server not reachable');
});

test('snapshots are named with their frame sequence', () => {
  assert.equal(snapshotFileName('overlay', '1519'), 'overlay-1519.jpg');
  assert.equal(snapshotFileName('distance', null, 7), 'distance-7.png');
  assert.equal(snapshotFileName('cloud', 'x'), 'cloud-unknown.ply');
  assert.throws(() => snapshotFileName('left', '1'), /expected overlay, distance or cloud/);
});

test('the frame rate counts the frames of the last 2 s', () => {
  const rate = new RateCounter(2000);
  for (let t = 0; t <= 1000; t += 100) rate.add(t);
  assert.equal(rate.rate(1000), 10);
  assert.equal(rate.rate(3500), 0, 'no frames in the window');
});
