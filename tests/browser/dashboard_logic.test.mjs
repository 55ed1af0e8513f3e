// The dashboard frame's decisions without a browser: the byte meter, the key registry, which
// layout to start with and what a kept/saved layout must look like, the session a window sees,
// the telemetry's frame history, the status figures and the arm's side view.
import assert from 'node:assert/strict';
import {readFileSync} from 'node:fs';
import test from 'node:test';

const web = new URL('../../web/', import.meta.url);
const {Meter, formatRate} = await import(new URL('lib/meter.js', web));
const {KeyRegistry} = await import(new URL('lib/keys.js', web));
const layouts = await import(new URL('shell/layouts.js', web));
const {sessionFromRoute, sessionFromAccess, accessFromSession, sameSession} =
    await import(new URL('lib/session.js', web));
const {Access} = await import(new URL('access.js', web));
const {FrameHistory, socketUrl, RATE_HZ} = await import(new URL('lib/telemetry.js', web));
const {initialThin, safetyOf} = await import(new URL('lib/context.js', web));
const {statusFigures} = await import(new URL('lib/figures.js', web));
const arm = await import(new URL('lib/arm_view.js', web));
const {Api, describeFailure} = await import(new URL('lib/api.js', web));

const example =
    JSON.parse(readFileSync(new URL('../../shared/status.example.json', import.meta.url), 'utf8'));

test('meter: bytes per second over the last 5 s, per kind and in total; old bytes drop out', () => {
  let now = 0;
  const meter = new Meter(() => now);
  meter.add('video', 50000);
  now = 1000;
  meter.add('telemetry', 1000);
  meter.add('api', 4000);
  let rates = meter.rates();
  assert.equal(rates.video, 10000);
  assert.equal(rates.telemetry, 200);
  assert.equal(rates.api, 800);
  assert.equal(rates.cloud, 0);
  assert.equal(rates.total, 11000);
  now = 5500;  // the video bytes of t=0 are older than 5 s now
  rates = meter.rates();
  assert.equal(rates.video, 0);
  assert.equal(rates.total, 1000);
  assert.throws(() => meter.add('audio', 1), /unknown kind "audio"; expected one of video/);
  meter.add('cloud', NaN);  // ignored, not a crash
  assert.equal(meter.rates().cloud, 0);
  assert.equal(formatRate(1234), '1.2 kB/s');
  assert.equal(formatRate(56789), '57 kB/s');
  assert.equal(formatRate(2.5e6), '2.5 MB/s');
  assert.equal(formatRate(undefined), '—');
});

test('keys: the latest registration runs, unregister removes it, fields keep their keys', () => {
  const keys = new KeyRegistry();
  const ran = [];
  keys.register('1', 'Control layout', () => ran.push('control'));
  const off = keys.register('1', 'overridden', () => ran.push('override'));
  keys.register('[', 'Alpha down', () => ran.push('alpha'));
  assert.deepEqual(keys.list().map((k) => k.key), ['1', '[']);
  assert.equal(keys.list()[0].description, 'overridden');
  assert.equal(keys.dispatch({key: '1', target: {tagName: 'BODY'}}), true);
  off();
  keys.dispatch({key: '1', target: {tagName: 'BODY'}});
  assert.deepEqual(ran, ['override', 'control']);
  assert.equal(keys.dispatch({key: '[', target: {tagName: 'INPUT', type: 'text'}}), false);
  assert.equal(keys.dispatch({key: '[', target: {tagName: 'INPUT', type: 'checkbox'}}), true);
  assert.equal(keys.dispatch({key: '[', ctrlKey: true, target: {tagName: 'BODY'}}), false);
  assert.equal(keys.dispatch({key: 'x', target: {tagName: 'BODY'}}), false);
  assert.throws(() => keys.register('', 'nothing', () => {}), /non-empty string/);
  assert.throws(() => keys.register('g', 'no function', null), /must be a function/);
});

test('layouts: the named three with their windows; start from ?layout=, the last one, or control', () => {
  assert.deepEqual(layouts.LAYOUT_NAMES, ['control', 'approach', 'fine']);
  const ids = (name) => layouts.NAMED_LAYOUTS[name].steps.map((s) => s.id);
  assert.deepEqual(ids('control'), ['overlay', 'cloud', 'params']);
  assert.deepEqual(ids('approach'), ['left', 'distance', 'cloud']);
  assert.deepEqual(ids('fine'), ['overlay']);
  assert.equal(layouts.WINDOW_IDS.length, 9);
  // calibrate: from the window menu only, in no named layout.
  assert.ok(layouts.WINDOW_IDS.includes('calibrate'));
  assert.ok(layouts.LAYOUT_NAMES.every((name) => !ids(name).includes('calibrate')));
  assert.deepEqual(layouts.startLayout('?layout=approach', 'fine'), {name: 'approach', saved: false});
  assert.deepEqual(layouts.startLayout('', 'fine'), {name: 'fine', saved: false});
  assert.deepEqual(layouts.startLayout('', null), {name: 'control', saved: false});
  assert.deepEqual(layouts.startLayout('?layout=night-shift', null), {name: 'night-shift', saved: true});
  assert.match(layouts.startLayout('?layout=night%20shift', null).error, /saved layout name/);
  const bad = layouts.startLayout('?layout=%3Cscript%3E', 'approach');
  assert.equal(bad.name, 'control');
  assert.match(bad.error, /neither control, approach, fine nor a saved layout name/);
  assert.equal(layouts.storageKey('fine'), 'rovdepth.layout.fine');
  assert.equal(layouts.storageKey('night-shift'), 'rovdepth.layout.saved:night-shift');
});

test('layouts: a document is checked before the dock is cleared for it', () => {
  const dock = {
    grid: {root: {type: 'branch', data: []}, width: 800, height: 600, orientation: 'HORIZONTAL'},
    panels: {overlay: {id: 'overlay', contentComponent: 'overlay', title: 'Overlay'}},
  };
  assert.deepEqual(layouts.checkLayoutDocument({version: 1, dock}), {dock});
  assert.match(layouts.checkLayoutDocument(null).error, /not a JSON object/);
  assert.match(layouts.checkLayoutDocument({version: 2, dock}).error, /version 2; expected 1/);
  assert.match(layouts.checkLayoutDocument({version: 1}).error, /no "dock" object/);
  assert.match(layouts.checkLayoutDocument({version: 1, dock: {panels: {}}}).error, /no grid/);
  assert.match(
      layouts.checkLayoutDocument({version: 1, dock: {...dock, panels: {}}}).error, /no windows/);
  const foreign = {...dock, panels: {x: {id: 'x', contentComponent: 'radar'}}};
  assert.match(
      layouts.checkLayoutDocument({version: 1, dock: foreign}).error,
      /windows this page does not know \(x\); expected overlay, left/);
  assert.deepEqual(layouts.windowsOf(dock), ['overlay']);
  assert.deepEqual(layouts.savedNameFromInput('  dive-3_approach.v2 '), {name: 'dive-3_approach.v2'});
  assert.match(layouts.savedNameFromInput('dive 3').error, /no spaces/);
  assert.match(layouts.savedNameFromInput('').error, /Type a name/);
  assert.match(layouts.savedNameFromInput('a/b').error, /only letters, digits/);
  assert.match(layouts.savedNameFromInput('x'.repeat(65)).error, /65 characters; at most 64/);
});

test('session: the route\'s answer, or what the sign-in learnt; only the pilot may change', () => {
  const pilot = sessionFromRoute(200, {role: 'pilot', via: 'cookie', open_reads: false, can_write: true});
  assert.deepEqual(
      [pilot.role, pilot.canWrite, pilot.readOnlyReason], ['pilot', true, null]);
  const observer =
      sessionFromRoute(200, {role: 'observer', via: 'cookie', open_reads: true, can_write: false});
  assert.equal(observer.canWrite, false);
  assert.match(observer.readOnlyReason, /^Observer: .*pilot's token/);
  const anyone = sessionFromRoute(200, {role: null, via: null, open_reads: true, can_write: false});
  assert.match(anyone.readOnlyReason, /anyone may watch/);
  assert.deepEqual(accessFromSession(anyone), {access: Access.OPEN, role: null});
  assert.deepEqual(accessFromSession(observer), {access: Access.SIGNED_IN, role: 'observer'});
  const closed = sessionFromRoute(200, {role: null, via: null, open_reads: false, can_write: false});
  assert.deepEqual(accessFromSession(closed), {access: Access.NEEDED, role: null});
  // An older server: no route, the page goes by its own sign-in.
  assert.equal(sessionFromRoute(405, null), null);
  assert.equal(sessionFromRoute(200, {role: 'admin'}), null);
  assert.equal(sessionFromAccess(Access.SIGNED_IN, 'pilot').canWrite, true);
  const afterReload = sessionFromAccess(Access.SIGNED_IN, null);
  assert.equal(afterReload.canWrite, false);
  assert.match(afterReload.readOnlyReason, /Role unknown/);
  assert.equal(sameSession(pilot, {...pilot, via: 'bearer'}), true);
  assert.equal(sameSession(pilot, observer), false);
});

test('telemetry: the last 64 frames by sequence; ws URL beside the page; thin asks less', () => {
  const history = new FrameHistory(64);
  for (let s = 0; s < 100; s++) history.add({type: 'frame', sequence: s});
  assert.equal(history.get(35), null);
  assert.equal(history.get(36).sequence, 36);
  assert.equal(history.get(99).sequence, 99);
  history.add({sequence: 'x'});  // ignored
  assert.equal(socketUrl('ws/v1/telemetry', 'http://h:8080/rov/?layout=fine'), 'ws://h:8080/rov/ws/v1/telemetry');
  assert.equal(socketUrl('ws/v1/telemetry', 'https://h/'), 'wss://h/ws/v1/telemetry');
  assert.ok(RATE_HZ.thin < RATE_HZ.normal);
  assert.equal(initialThin('?thin=1', null), true);
  assert.equal(initialThin('?thin=0', 'thin'), false);
  assert.equal(initialThin('', 'thin'), true);
  assert.equal(initialThin('', null), false);
});

test('safety payload: title and detail of the worst banner, LIVE when none', () => {
  const live = safetyOf({trusted: true, level: 'ok', banners: [], sinceStatusMs: 10});
  assert.deepEqual([live.trusted, live.title], [true, 'LIVE']);
  const lost = safetyOf({
    trusted: false,
    level: 'lost',
    banners: [{level: 'lost', title: 'CONNECTION LOST', detail: 'server not reachable'}],
    sinceStatusMs: 2000,
  });
  assert.deepEqual([lost.trusted, lost.level, lost.title, lost.detail],
                   [false, 'lost', 'CONNECTION LOST', 'server not reachable']);
});

test('status figures: every figure of the example status, "—" without one', () => {
  const byKey = (figures) => Object.fromEntries(figures.map((f) => [f.key, f]));
  const rates = {video: 100000, cloud: 0, telemetry: 2000, api: 1000, total: 103000};
  const f = byKey(statusFigures({
    status: example,
    sinceStatusMs: 60,
    session: {role: 'observer', canWrite: false, readOnlyReason: 'Observer: watch only'},
    rates,
    telemetryState: 'open',
    thin: true,
  }));
  assert.equal(f.fps.value, '6.5');
  assert.equal(f.latency.value, '292 ms');
  assert.equal(f['latency-p95'].value, '317 ms');
  assert.equal(f.drops.value, '77');
  assert.equal(f.drops.detail, 'depth 0, match 77');
  assert.equal(f['stereo-age'].value, '200 ms');  // 140 ms old when sent + 60 ms since
  assert.equal(f['arm-age'].value, '12 ms');
  assert.equal(f['stage-failures'].value, 'none');
  assert.equal(f.source.value, 'synthetic dive');
  assert.equal(f.matcher.value, 'elas');
  assert.equal(f.session.value, 'observer');
  assert.equal(f.bandwidth.label, 'bandwidth (thin link)');
  assert.equal(f.bandwidth.value, '103 kB/s');
  assert.match(f.bandwidth.detail, /^video 100 kB\/s, cloud 0\.0 kB\/s/);
  const failing = byKey(statusFigures({
    status: {...example, stage_failures: [{stage: 'camera', state: 'down', consecutive: 9, last_error: 'no frames'}]},
  }));
  assert.equal(failing['stage-failures'].value, 'camera down');
  assert.equal(failing['stage-failures'].bad, true);
  assert.match(failing['stage-failures'].detail, /camera: no frames \(9×\)/);
  assert.equal(f['joints-input'].value, 'CANopen on can0: ok');
  assert.equal(f['joints-input'].detail, '');
  assert.equal(f['joints-input'].bad, false);
  const joints = structuredClone(example.inputs.joints);
  joints.state = 'timed out';
  joints.reason = 'q3 (node 3): no heartbeat for 1.4 s (last: operational) (and 1 more)';
  Object.assign(joints.channels[2], {ok: false, detail: 'no heartbeat for 1.4 s (last: operational)'});
  Object.assign(joints.channels[4], {ok: false, detail: 'no position for 0.3 s'});
  const silent = byKey(statusFigures({status: {...example, inputs: {joints}}}));
  assert.equal(silent['joints-input'].value, 'CANopen on can0: timed out');
  assert.equal(silent['joints-input'].bad, true);
  assert.equal(silent['joints-input'].detail,
               'q3 (node 3): no heartbeat for 1.4 s (last: operational); q5 (node 5): no position for 0.3 s');
  assert.equal(f['stereo-input'].value, 'GigE Aravis-ROVL + Aravis-ROVR: ok');
  assert.equal(f['stereo-input'].bad, false);
  const stereo = structuredClone(example.inputs.stereo);
  Object.assign(stereo, {state: 'no device', reason: 'right camera Aravis-ROVR: not found'});
  Object.assign(stereo.channels[1], {ok: false, detail: 'Aravis-ROVR: not found (3 tries)'});
  const lost = byKey(statusFigures({status: {...example, inputs: {stereo, joints: example.inputs.joints}}}));
  assert.equal(lost['stereo-input'].value, 'GigE Aravis-ROVL + Aravis-ROVR: no device');
  assert.equal(lost['stereo-input'].bad, true);
  assert.equal(lost['stereo-input'].detail, 'right: Aravis-ROVR: not found (3 tries)');
  const none = byKey(statusFigures({status: null}));
  for (const key of ['fps', 'latency', 'drops', 'valid', 'stereo-age', 'source', 'stereo-input', 'joints-input'])
    assert.equal(none[key].value, '—', key);
  assert.equal(none['stereo-age'].bad, false);
});

/** A translation-only 4x4, row-major. */
const at = (x, y, z) => [1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, z, 0, 0, 0, 1];

test('side view: origins in the x–z plane, z up, equal scale; a grown box; bad chains named', () => {
  const message = {
    frames: [
      {name: 'base', base_from_frame: at(0, 0, 0)},
      {name: 'link1', base_from_frame: at(0, 50, 229)},
      {name: 'tool', base_from_frame: at(450, 0, 229)},
    ],
  };
  const {origins} = arm.chainOrigins(message);
  assert.deepEqual(origins.map((o) => [o.name, o.x, o.z]), [['base', 0, 0], ['link1', 0, 229], ['tool', 450, 229]]);
  const bounds = arm.boundsOf(origins, 0);
  assert.deepEqual(bounds, {minX: 0, maxX: 450, minZ: 0, maxZ: 229});
  const {points, scale} = arm.project(origins, bounds, 470, 249, 10);
  assert.equal(scale, 1);
  assert.deepEqual(points.map((p) => [p.u, p.v]), [[10, 239], [10, 10], [460, 10]]);
  assert.equal(arm.polylinePoints(points), '10.0,239.0 10.0,10.0 460.0,10.0');
  const grown = arm.unionBounds(bounds, {minX: -100, maxX: 200, minZ: 0, maxZ: 500});
  assert.deepEqual(grown, {minX: -100, maxX: 450, minZ: 0, maxZ: 500});
  assert.match(arm.chainOrigins(null).error, /no arm pose/);
  assert.match(arm.chainOrigins({frames: [message.frames[0]]}).error, /fewer than 2/);
  assert.match(
      arm.chainOrigins({frames: [message.frames[0], {name: 'x', base_from_frame: [1, 2]}]}).error,
      /arm\.frames\[1\]\.base_from_frame is not 16 finite numbers/);
  assert.deepEqual([...arm.framesOutsideLimits([1, 4, 9])], ['link1', 'link4']);
  assert.equal(arm.gridStep(1000), 200);
  assert.equal(arm.gridStep(90), 20);
});

test('api: relative paths only, JSON both ways, the error envelope unpacked, bytes counted', async () => {
  let now = 0;
  const meter = new Meter(() => now);
  const calls = [];
  const api = new Api({
    meter,
    base: 'http://h/',
    fetch: async (url, init) => {
      calls.push({url, init});
      if (init.method === 'PATCH')
        return new Response(JSON.stringify({error: {code: 'invalid', message: 'alpha = 2: expected 0 … 1'}}), {status: 422});
      return new Response('{"ok":1}', {status: 200});
    },
  });
  const good = await api.request('GET', 'api/v1/params');
  assert.deepEqual([good.ok, good.status, good.body, good.problem], [true, 200, {ok: 1}, null]);
  const refused = await api.request('PATCH', 'api/v1/params', {overlay: {alpha: 2}},
                                    {contentType: 'application/merge-patch+json'});
  assert.equal(refused.ok, false);
  assert.equal(refused.problem.message, 'alpha = 2: expected 0 … 1');
  assert.equal(calls[1].init.headers['Content-Type'], 'application/merge-patch+json');
  assert.equal(calls[1].init.body, '{"overlay":{"alpha":2}}');
  assert.equal(calls[0].url, 'http://h/api/v1/params');
  assert.equal(describeFailure(refused), 'Refused: alpha = 2: expected 0 … 1 (422)');
  assert.ok(meter.rates().api > 0);
  const absolute = await api.request('GET', '/api/v1/params');
  assert.match(absolute.error, /must be relative/);
  const down = new Api({meter, fetch: async () => { throw new TypeError('fetch failed'); }});
  const failed = await down.request('GET', 'api/v1/status');
  assert.deepEqual([failed.ok, failed.status], [false, 0]);
  assert.match(failed.error, /server not reachable/);
});

test('telemetry client: asks its rate on open and on a switch, counts bytes, reopens after a loss', async () => {
  const {TelemetryClient} = await import(new URL('lib/telemetry.js', web));
  const sockets = [];
  class FakeSocket {
    constructor(url) {
      this.url = url;
      this.readyState = 0;
      this.sent = [];
      this.listeners = {};
      sockets.push(this);
    }
    addEventListener(type, fn) {
      (this.listeners[type] ??= []).push(fn);
    }
    fire(type, event = {}) {
      for (const fn of this.listeners[type] ?? []) fn(event);
    }
    send(text) {
      this.sent.push(text);
    }
    close() {
      this.readyState = 3;
    }
  }
  let now = 0;
  const meter = new Meter(() => now);
  const messages = [];
  const client = new TelemetryClient(
      {url: 'ws://h/ws/v1/telemetry', meter, onMessage: (m) => messages.push(m), WebSocketImpl: FakeSocket});
  client.rateHz = RATE_HZ.thin;
  client.start();
  assert.equal(sockets.length, 1);
  sockets[0].readyState = 1;
  sockets[0].fire('open');
  assert.deepEqual(sockets[0].sent, ['{"rate_hz":2}']);
  assert.equal(client.state, 'open');
  sockets[0].fire('message', {data: '{"type":"frame","sequence":7}'});
  sockets[0].fire('message', {data: 'not json'});
  assert.deepEqual(messages, [{type: 'frame', sequence: 7}]);
  assert.ok(meter.rates().telemetry > 0);
  client.setRate(RATE_HZ.normal);
  assert.equal(sockets[0].sent[1], '{"rate_hz":30}');
  sockets[0].fire('close');
  assert.equal(client.state, 'closed');
  await new Promise((resolve) => setTimeout(resolve, 600));  // the first retry waits 0.5 s
  assert.equal(sockets.length, 2, 'reopened after the loss');
  client.stop();
  await new Promise((resolve) => setTimeout(resolve, 600));
  assert.equal(sockets.length, 2, 'no retry once stopped');
});

test('recording: the state in words; only the pilot may start or stop; a fault stop is named', async () => {
  const {recordingView} = await import(new URL('lib/recording.js', web));
  const pilot = {canWrite: true};
  const observer = {canWrite: false, readOnlyReason: 'Observer: read-only.'};
  const progress = {name: 'dive-1', frames: 42, dropped_frames: 0, bytes: 12 * 1024 * 1024, seconds: 4.2,
                    state: 'recording', stop_reason: ''};
  const unknown = recordingView(null, pilot);
  assert.equal(unknown.value, '—');
  assert.equal(unknown.disabled, true);
  const idle = recordingView({recording: false, current: null, last: null}, pilot);
  assert.deepEqual([idle.value, idle.button, idle.action, idle.disabled], ['not recording', 'Record', 'start', false]);
  const running = recordingView({recording: true, current: progress, last: null}, pilot);
  assert.deepEqual([running.value, running.button, running.action], ['REC', 'Stop recording', 'stop']);
  assert.equal(running.detail, 'dive-1: 42 frames, 12 MB, 4 s');
  const watching = recordingView({recording: true, current: progress, last: null}, observer);
  assert.equal(watching.disabled, true);
  assert.equal(watching.reason, 'Observer: read-only.');
  const full = recordingView({recording: false, current: null,
                              last: {...progress, state: 'stopped', dropped_frames: 3,
                                     stop_reason: 'disk full: 498 MB free, the limit is 512 MB'}}, pilot);
  assert.equal(full.bad, true);
  assert.equal(full.detail,
               'last: dive-1: 42 frames, 3 dropped, 12 MB, 4 s — stopped: disk full: 498 MB free, the limit is 512 MB');
});

test('calibration: which of the flow\'s buttons a session may press, and the state in words', async () => {
  const {calibrationView, boardOutline} = await import(new URL('lib/calibration.js', web));
  const pilot = {canWrite: true, readOnlyReason: null};
  const observer = {canWrite: false, readOnlyReason: 'Observer: read-only.'};
  const corners = (found) => ({found, corners: found ? Array.from({length: 54}, (_, i) => [i, i]) : []});
  const base = {
    board: {cols: 9, rows: 6, square_mm: 25}, image: {width_px: 640, height_px: 480},
    auto: {on: false, captured: 0},
    detection: {sequence: 12, age_ms: 40, seconds: 0.05, still_s: 0.4, left: corners(true), right: corners(false),
                left_rectified: []},
    coverage: {cols: 16, rows: 12, left: {counts: [], fraction: 0}, right: {counts: [], fraction: 0}},
    session: null, views: [], run: {state: 'idle', progress: 0, stage: '', method: null, error: null},
    result: null, applied: null, saved: null,
  };
  const unknown = calibrationView(null, pilot);
  assert.equal(unknown.capture.disabled, true);
  const halfSeen = calibrationView(base, pilot);
  assert.equal(halfSeen.capture.disabled, true, 'the board must be seen in both');
  assert.match(halfSeen.capture.title, /both cameras/);
  assert.equal(halfSeen.detection, 'Board seen in the left camera, not seen in the right (frame 12, still 0.4 s)');
  const seen = calibrationView({...base, detection: {...base.detection, right: corners(true)}}, pilot);
  assert.equal(seen.capture.disabled, false);
  assert.equal(seen.run.disabled, true);
  assert.match(seen.run.title, /at least 3 views \(0 so far\)/);
  const view = (n, rms) => ({name: `view-0${n}`, sequence: n, left_file: '', right_file: '', rms_left_px: rms,
                             rms_right_px: rms, used: rms === null ? null : true, outlier: false});
  const three = {...base, views: [view(1, null), view(2, null), view(3, null)]};
  assert.equal(calibrationView(three, pilot).run.disabled, false);
  assert.equal(calibrationView(three, pilot, {busy: true}).run.disabled, true, 'one request at a time');
  const running = calibrationView({...three, run: {state: 'running', progress: 0.42, stage: 'stereo', method: 'zhang', error: null}}, pilot);
  assert.equal(running.progress, '42 % — stereo');
  assert.equal(running.run.disabled, true);
  assert.equal(running.drop.disabled, true);
  const done = calibrationView({...base, views: [view(1, 0.2), view(2, 0.25), view(3, 0.3)],
                                run: {state: 'done', progress: 1, stage: 'done', method: 'zhang', error: null},
                                result: {rms_px: 0.2512}}, pilot);
  assert.equal(done.progress, 'zhang: rms 0.251 px over 3 views');
  assert.equal(done.apply.disabled, false);
  assert.deepEqual(done.views[0], {name: 'view-01', left: '0.200 px', right: '0.200 px', note: 'used', bad: false});
  assert.equal(calibrationView({...three, run: {...three.run, state: 'failed', error: 'degenerate poses'}}, pilot).progress,
               'Refused: degenerate poses');
  const readOnly = calibrationView({...three, result: {rms_px: 0.2}}, observer);
  for (const key of ['capture', 'auto', 'run', 'apply', 'save', 'drop']) {
    assert.equal(readOnly[key].disabled, true, key);
    assert.equal(readOnly[key].title, 'Observer: read-only.', key);
  }
  const board = Array.from({length: 54}, (_, i) => [i % 9, Math.floor(i / 9)]);
  assert.deepEqual(boardOutline(board, base.board), [[0, 0], [8, 0], [8, 5], [0, 5]]);
  assert.deepEqual(boardOutline(board.slice(1), base.board), []);
});
