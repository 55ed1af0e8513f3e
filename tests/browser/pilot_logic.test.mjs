// The pilot page's decisions without a browser: when the distance may be shown as current, what
// the banner says, the colour map the legend draws, and the sign-in. Runs the page's own modules
// from web/.
import assert from 'node:assert/strict';
import {readFileSync} from 'node:fs';
import test from 'node:test';

const web = new URL('../../web/', import.meta.url);
const {StatusWatch, Level, STATUS_MAX_AGE_MS} = await import(new URL('safety.js', web));
const {
  BUILT_IN_MAPS,
  DEFAULT_STOPS,
  parseColormap,
  parseColormapFile,
  selectColormap,
  colourAt,
  scalePosition,
  cssGradient,
} = await import(new URL('colormap.js', web));
const {
  Access,
  accessFromAnswers,
  accessSummary,
  errorMessage,
  loginOutcome,
  retryAfterSeconds,
  signInNotice,
  streamShouldRun,
  tokenFromInput,
} = await import(new URL('access.js', web));
const colormapFile =
    JSON.parse(readFileSync(new URL('../../shared/colormap.json', import.meta.url), 'utf8'));
const {formatMm, formatReadable, formatAge} = await import(new URL('format.js', web));

const example =
    JSON.parse(readFileSync(new URL('../../shared/status.example.json', import.meta.url), 'utf8'));

/** The example status with `patch` merged in (one level deep per object). */
function statusWith(patch = {}) {
  const s = structuredClone(example);
  for (const [key, value] of Object.entries(patch)) {
    s[key] = value !== null && typeof value === 'object' && !Array.isArray(value) ?
        {...s[key], ...value} :
        value;
  }
  return s;
}

/** A watch fed a status every 250 ms for `seconds`, with sequence and uptime advancing. */
function liveWatch(patch = {}, seconds = 2) {
  const watch = new StatusWatch();
  let now = 0;
  for (let k = 0; now <= seconds * 1000; k++, now += 250) {
    const s = statusWith(patch);
    s.frame.sequence = 100 + k * 2;
    s.server.uptime_s = 10 + now / 1000;
    watch.accept(s, now);
  }
  return {watch, now: now - 250};
}

test('a failing or down stage is named with its error; a recovered one is not', () => {
  const failure = (stage, state, consecutive = 3) => ({
    stage,
    state,
    consecutive,
    last_error: 'matcher broke',
    last_error_age_ms: 120,
  });
  let {watch, now} = liveWatch({stage_failures: [failure('match', 'failing')]});
  let verdict = watch.assess(now);
  assert.deepEqual(verdict.banners.map((b) => b.title), ['MATCHER ERROR']);
  assert.equal(verdict.banners[0].detail, 'matcher broke');
  assert.equal(verdict.banners[0].short, 'match failing');

  ({watch, now} = liveWatch({stage_failures: [failure('capture', 'down', 12)]}));
  verdict = watch.assess(now);
  assert.deepEqual(verdict.banners.map((b) => b.title), ['CAMERA ERROR']);
  assert.match(verdict.banners[0].detail, /down after 12 failures in a row, retried once a second/);

  ({watch, now} = liveWatch({stage_failures: [failure('match', 'recovered', 0)]}));
  assert.deepEqual(watch.assess(now).banners, []);
});

test('a fresh status is trusted and raises no banner', () => {
  const {watch, now} = liveWatch();
  const verdict = watch.assess(now + 100);
  assert.equal(verdict.level, Level.OK);
  assert.equal(verdict.trusted, true);
  assert.deepEqual(verdict.banners, []);
});

test('nothing received yet: waiting, not trusted', () => {
  const verdict = new StatusWatch().assess(0);
  assert.equal(verdict.level, Level.WAITING);
  assert.equal(verdict.trusted, false);
});

test('a status older than the limit means the connection is lost', () => {
  const {watch, now} = liveWatch();
  // (140 ms old at the status, so the frame itself stays within its 1 s limit for 800 ms.)
  assert.equal(watch.assess(now + STATUS_MAX_AGE_MS - 200).trusted, true);
  const verdict = watch.assess(now + 2300);
  assert.equal(verdict.level, Level.LOST);
  assert.equal(verdict.trusted, false);
  assert.equal(verdict.banners[0].title, 'CONNECTION LOST');
  assert.match(verdict.banners[0].detail, /no status for 2\.3 s/);
});

test('a failed request is reported at once, and hides consequences of the old status', () => {
  const {watch, now} = liveWatch({joints_outside_limits: [2]});
  watch.fail('server not reachable', now + 50);
  const verdict = watch.assess(now + 60);
  assert.equal(verdict.level, Level.LOST);
  assert.equal(verdict.banners.length, 1);
  assert.match(verdict.banners[0].detail, /server not reachable/);
  // The next good status clears it.
  const s = statusWith({joints_outside_limits: [2]});
  s.frame.sequence = 999;
  s.server.uptime_s = 99;
  watch.accept(s, now + 300);
  assert.equal(watch.assess(now + 310).level, Level.WARNING);
});

test('fresh.stereo false: NO SIGNAL with the frame age grown by the time since the status', () => {
  const {watch, now} = liveWatch({fresh: {stereo: false, stereo_age_ms: 2000}});
  const verdict = watch.assess(now + 300);
  assert.equal(verdict.level, Level.NO_SIGNAL);
  assert.equal(verdict.trusted, false);
  assert.equal(verdict.banners[0].title, 'NO SIGNAL');
  assert.match(verdict.banners[0].detail, /stereo frame 2\.3 s old/);
});

test('a stereo age past its limit is not trusted even if the flag says fresh', () => {
  const {watch, now} =
      liveWatch({fresh: {stereo: true, stereo_age_ms: 950, stereo_limit_ms: 1000}});
  assert.equal(watch.assess(now + 10).trusted, true);
  assert.equal(watch.assess(now + 100).level, Level.NO_SIGNAL);
});

test('a frame sequence that stops advancing means NO SIGNAL even if the server says fresh', () => {
  const watch = new StatusWatch();
  for (let now = 0; now <= 2000; now += 250) {
    const s = statusWith();
    s.server.uptime_s = 10 + now / 1000;
    watch.accept(s, now);  // sequence stays at the example's 87
  }
  const verdict = watch.assess(2000);
  assert.equal(verdict.level, Level.NO_SIGNAL);
  assert.match(verdict.banners[0].detail, /frame 87 unchanged/);
});

test('a server clock that stops advancing means the status is frozen', () => {
  const watch = new StatusWatch();
  for (let now = 0, k = 0; now <= 4000; now += 250, k++) {
    const s = statusWith();
    s.frame.sequence = k;  // the sequence moves, the uptime does not
    watch.accept(s, now);
  }
  const verdict = watch.assess(4000);
  assert.equal(verdict.trusted, false);
  assert.equal(verdict.banners[0].title, 'STATUS FROZEN');
});

test('fresh.arm false: STALE with the arm pose age', () => {
  const {watch, now} = liveWatch({fresh: {arm: false, arm_age_ms: 812}});
  const verdict = watch.assess(now + 10);
  assert.equal(verdict.level, Level.STALE);
  assert.equal(verdict.trusted, false);
  assert.equal(
      `${verdict.banners[0].title} — ${verdict.banners[0].detail}`, 'STALE — arm pose 0.8 s old');
});

test('a joint feed that says why it is silent: the banner names the encoder', () => {
  const {watch, now} = liveWatch({
    fresh: {arm: false, arm_age_ms: 1412},
    inputs: {
      joints: {
        name: 'CANopen on can0', type: 'canopen', state: 'timed out', state_age_ms: 1200,
        reason: 'q3 (node 3): no heartbeat for 1.4 s (last: operational)', channels: [], counters: {},
      },
    },
  });
  const verdict = watch.assess(now + 10);
  assert.equal(verdict.level, Level.STALE);
  assert.equal(
      verdict.banners[0].detail,
      'arm pose 1.4 s old — CANopen on can0: q3 (node 3): no heartbeat for 1.4 s (last: operational)');
});

test('a camera pair that says why there is no signal: the banner names the camera', () => {
  const {watch, now} = liveWatch({
    fresh: {stereo: false, stereo_age_ms: 2300},
    inputs: {
      stereo: {
        name: 'GigE Aravis-ROVL + Aravis-ROVR', type: 'gige', state: 'no device', state_age_ms: 2100,
        reason: 'right camera Aravis-ROVR: not found', channels: [], counters: {},
      },
    },
  });
  const verdict = watch.assess(now + 10);
  assert.equal(verdict.level, Level.NO_SIGNAL);
  assert.equal(verdict.banners[0].detail,
               'stereo frame 2.3 s old — GigE Aravis-ROVL + Aravis-ROVR: right camera Aravis-ROVR: not found');
  // A healthy pair adds nothing to a stale frame's banner (the reason is the age itself).
  const ok = liveWatch({fresh: {stereo: false, stereo_age_ms: 2300},
                        inputs: {stereo: {name: 'synthetic dive', state: 'ok', reason: ''}}});
  assert.equal(ok.watch.assess(ok.now + 10).banners[0].detail, 'stereo frame 2.3 s old');
});

test('an arm offset from the image past the limit is stale even if the flag says fresh', () => {
  const {watch, now} = liveWatch({fresh: {arm: true, arm_offset_ms: 450, arm_limit_ms: 200}});
  const verdict = watch.assess(now + 10);
  assert.equal(verdict.level, Level.STALE);
  assert.match(verdict.banners[0].detail, /0\.5 s older than the image/);
});

test('a status without freshness is never trusted', () => {
  const {watch, now} = liveWatch({fresh: null});
  const verdict = watch.assess(now + 10);
  assert.equal(verdict.trusted, false);
  assert.equal(verdict.banners[0].title, 'STATUS INCOMPLETE');
});

test('joints outside their limits warn but leave a current distance trusted', () => {
  const {watch, now} = liveWatch({joints_outside_limits: [1, 3]});
  const verdict = watch.assess(now + 10);
  assert.equal(verdict.level, Level.WARNING);
  assert.equal(verdict.trusted, true);
  assert.match(verdict.banners[0].detail, /J2, J4 outside their limits/);
});

test('several problems: worst first', () => {
  const {watch, now} = liveWatch({fresh: {arm: false, stereo: false}, joints_outside_limits: [0]});
  const titles = watch.assess(now + 10).banners.map((b) => b.title);
  assert.deepEqual(titles, ['NO SIGNAL', 'STALE', 'JOINT LIMITS']);
});

const plain = (stops) => stops.map((s) => ({position: s.position, rgb: [...s.rgb]}));

test('shared/colormap.json parses and equals the built-in stops', () => {
  const {stops, error} = parseColormap(colormapFile);
  assert.equal(error, null);
  assert.deepEqual(stops, plain(DEFAULT_STOPS));
  // Every map of the file has a built-in copy, stop for stop, and nothing else is built in.
  const file = parseColormapFile(colormapFile);
  assert.deepEqual(file.errors, {});
  assert.equal(file.error, null);
  assert.deepEqual(Object.keys(file.maps).sort(), Object.keys(BUILT_IN_MAPS).sort());
  for (const [name, builtIn] of Object.entries(BUILT_IN_MAPS))
    assert.deepEqual(file.maps[name], plain(builtIn.stops), name);
});

test('the legend takes the map the status names, from the file', () => {
  const file = parseColormapFile(colormapFile);
  const safe = selectColormap(file, 'colour-blind-safe');
  assert.equal(safe.error, null);
  assert.equal(safe.name, 'colour-blind-safe');
  assert.deepEqual(
      safe.stops,
      colormapFile.maps['colour-blind-safe'].stops.map(({position, rgb}) => ({position, rgb})));
  assert.deepEqual([safe.near, safe.far], ['bright yellow', 'dark blue']);
  assert.deepEqual(selectColormap(file, 'rainbow').stops, plain(DEFAULT_STOPS));
  // A status without overlay.colormap (an older server): the file's default stops.
  const none = selectColormap(file, undefined);
  assert.equal(none.error, null);
  assert.equal(none.name, 'rainbow');
  // A map the file lacks: said on the legend, drawn with the default map.
  const unknown = selectColormap(file, 'viridis');
  assert.match(unknown.error, /colour map "viridis" is not in shared\/colormap\.json/);
  assert.equal(unknown.stops, DEFAULT_STOPS);
  assert.equal(unknown.near, 'the first colour');
  // Not loaded yet: the built-in copy of the named map, with a note.
  const early = selectColormap(null, 'colour-blind-safe');
  assert.equal(early.stops, BUILT_IN_MAPS['colour-blind-safe'].stops);
  assert.match(early.error, /not loaded; built-in stops shown/);
  // A malformed map is named with what is wrong; the well-formed ones stay usable.
  const broken = parseColormapFile({
    maps: {
      'rainbow': colormapFile.maps.rainbow,
      'colour-blind-safe':
          {stops: [{position: 0, rgb: [0, 0, 300]}, {position: 1, rgb: [0, 0, 0]}]},
    },
  });
  assert.deepEqual(Object.keys(broken.maps), ['rainbow']);
  const refused = selectColormap(broken, 'colour-blind-safe');
  assert.match(refused.error, /^colour-blind-safe colour map \[0\]\.rgb must be three numbers/);
  assert.equal(refused.stops, BUILT_IN_MAPS['colour-blind-safe'].stops);
  assert.match(parseColormapFile([]).error, /must be a JSON object/);
  assert.match(parseColormapFile({maps: []}).error, /"maps" must be an object/);
});

test('colour map: ends, midpoints, clamping, and malformed maps refused', () => {
  assert.deepEqual(colourAt(DEFAULT_STOPS, 0), [255, 0, 0]);
  assert.deepEqual(colourAt(DEFAULT_STOPS, 1), [0, 0, 255]);
  assert.deepEqual(colourAt(DEFAULT_STOPS, 0.125), [255, 127.5, 0]);
  assert.deepEqual(colourAt(DEFAULT_STOPS, 0.625), [0, 255, 127.5]);
  assert.equal(scalePosition(50, 100, 1500), 0);
  assert.equal(scalePosition(800, 100, 1500), 0.5);
  assert.equal(scalePosition(4000, 100, 1500), 1);
  assert.ok(Number.isNaN(scalePosition(800, 100, 100)));
  for (const bad
           of [[{position: 0, rgb: [0, 0, 0]}],
               [{position: 0, rgb: [0, 0]}, {position: 1, rgb: [0, 0, 0]}],
               [{position: 0.5, rgb: [0, 0, 0]}, {position: 1, rgb: [0, 0, 0]}], 'jet']) {
    const {stops, error} = parseColormap(bad);
    assert.ok(error, `accepted ${JSON.stringify(bad)}`);
    assert.equal(stops, DEFAULT_STOPS);
  }
  assert.equal(
      cssGradient(DEFAULT_STOPS, 'to right'),
      'linear-gradient(to right, rgb(255 0 0) 0.00%, rgb(255 255 0) 25.00%, rgb(0 255 0) 50.00%, rgb(0 255 255) 75.00%, rgb(0 0 255) 100.00%)');
});

test('formatting of distances and ages', () => {
  assert.equal(formatMm(142.4), '142 mm');
  assert.equal(formatMm(null), '—');
  assert.equal(formatReadable(412.3), '41.2 cm');
  assert.equal(formatReadable(1500), '1.50 m');
  assert.equal(formatAge(812), '0.8 s');
  assert.equal(formatAge(23400), '23 s');
});

test('a 401 asks for a sign-in: not CONNECTION LOST, old numbers forgotten, never trusted', () => {
  const {watch, now} = liveWatch();
  watch.requireSignIn('reading needs a role', now + 10);
  assert.equal(watch.status, null);
  for (const later of [now + 20, now + 60000]) {
    const verdict = watch.assess(later);
    assert.equal(verdict.level, Level.SIGN_IN);
    assert.equal(verdict.trusted, false);
    assert.deepEqual(verdict.banners.map((b) => b.title), ['SIGN IN']);
    assert.match(verdict.banners[0].detail, /^to see the distances/);
    assert.equal(verdict.banners[0].short, 'SIGN IN to see the distances');
  }
  // The server going away meanwhile is a lost connection again.
  watch.fail('server not reachable', now + 100);
  assert.equal(watch.assess(now + 110).banners[0].title, 'CONNECTION LOST');
  // Signed in: waiting for the first status, then live.
  watch.requireSignIn(null, now + 200);
  watch.forget();
  assert.equal(watch.assess(now + 210).level, Level.WAITING);
  const s = statusWith();
  s.frame.sequence = 5000;
  s.server.uptime_s = 500;
  watch.accept(s, now + 300);
  assert.equal(watch.assess(now + 310).level, Level.OK);
});

test('the token field: trimmed of the line break a copied file brings, refused when empty', () => {
  assert.deepEqual(tokenFromInput('  abcdef0123456789abcdef\n'), {token: 'abcdef0123456789abcdef'});
  assert.match(tokenFromInput('   ').error, /Paste the pilot or observer token/);
  assert.match(tokenFromInput('abc def').error, /one word without spaces/);
});

test('sign-in answers: role, refusal with the server\'s words, a 429 counted down', () => {
  assert.deepEqual(
      loginOutcome(200, {role: 'pilot', expires_in_s: 43200}, null, 0),
      {ok: true, role: 'pilot', expiresInS: 43200});
  assert.equal(loginOutcome(200, {role: 'admin'}, null, 0).ok, false);

  const envelope = (status, code, message) => ({error: {status, code, message}});
  const wrong = loginOutcome(
      401, envelope(401, 'unauthorized', 'the token is neither the pilot\'s nor the observer\'s'),
      null, 0);
  assert.deepEqual(wrong, {
    ok: false,
    kind: 'refused',
    message: 'the token is neither the pilot\'s nor the observer\'s',
  });
  assert.deepEqual(signInNotice(wrong, 0), {
    text: 'Refused: the token is neither the pilot\'s nor the observer\'s.',
    level: 'refused',
    canSubmit: true,
  });

  const limited = loginOutcome(
      429,
      envelope(
          429, 'too_many_failed_logins', 'more than 5 failed logins from this address within 10 s'),
      '7', 1000);
  assert.equal(limited.kind, 'wait');
  assert.equal(limited.untilMs, 8000);
  const during = signInNotice(limited, 1500);
  assert.equal(during.canSubmit, false);
  assert.equal(
      during.text,
      'More than 5 failed logins from this address within 10 s. Wait 7 s before the next try.');
  assert.match(signInNotice(limited, 7100).text, /Wait 1 s/);
  assert.deepEqual(
      signInNotice(limited, 8000), {text: 'You may try again now.', level: '', canSubmit: true});
  // No Retry-After (a proxy took it off): a cautious 10 s.
  assert.equal(loginOutcome(429, null, null, 0).untilMs, 10000);

  assert.match(loginOutcome(500, null, null, 0).message, /sign-in failed \(HTTP 500\)/);
  assert.match(
      loginOutcome(415, envelope(415, 'unsupported_media_type', 'needs application/json'), null, 0)
          .message,
      /HTTP 415\): needs application\/json/);
  assert.equal(signInNotice(null, 0).text, '');
  assert.equal(errorMessage({error: {message: ''}}), null);
  assert.equal(retryAfterSeconds('12'), 12);
  assert.equal(retryAfterSeconds('Wed, 21 Oct 2015 07:28:00 GMT'), null);
});

test('open reads, our session, or nothing: told apart by a request without the cookie', () => {
  assert.deepEqual(accessFromAnswers(401, null, 'pilot'), {access: Access.NEEDED, role: null});
  assert.deepEqual(accessFromAnswers(200, 200, null), {access: Access.OPEN, role: null});
  assert.deepEqual(accessFromAnswers(200, 401, null), {access: Access.SIGNED_IN, role: null});
  // Our own sign-in said the role: no need to ask.
  assert.deepEqual(
      accessFromAnswers(200, null, 'observer'), {access: Access.SIGNED_IN, role: 'observer'});
  assert.deepEqual(accessFromAnswers(200, 503, null), {access: Access.UNKNOWN, role: null});

  assert.deepEqual(
      accessSummary(Access.SIGNED_IN, 'pilot'), {text: 'signed in · pilot', action: 'signout'});
  assert.deepEqual(accessSummary(Access.SIGNED_IN, null), {text: 'signed in', action: 'signout'});
  assert.equal(accessSummary(Access.OPEN, null).action, 'signin');
  assert.equal(accessSummary(Access.NEEDED, null).action, null);
  assert.equal(streamShouldRun(Access.NEEDED), false);
  assert.equal(streamShouldRun(Access.UNKNOWN), true);
  assert.equal(streamShouldRun(Access.SIGNED_IN), true);
});
