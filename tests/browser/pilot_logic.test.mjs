// The pilot page's decisions without a browser: when the distance may be shown as current, what
// the banner says, and the colour map the legend draws. Runs the page's own modules from web/.
import assert from 'node:assert/strict';
import {readFileSync} from 'node:fs';
import test from 'node:test';

const web = new URL('../../web/', import.meta.url);
const {StatusWatch, Level, STATUS_MAX_AGE_MS} = await import(new URL('safety.js', web));
const {DEFAULT_STOPS, parseColormap, colourAt, scalePosition, cssGradient} =
    await import(new URL('colormap.js', web));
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
    stage, state, consecutive, last_error: 'matcher broke', last_error_age_ms: 120,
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

test('shared/colormap.json parses and equals the built-in stops', () => {
  const file =
      JSON.parse(readFileSync(new URL('../../shared/colormap.json', import.meta.url), 'utf8'));
  const {stops, error} = parseColormap(file);
  assert.equal(error, null);
  assert.deepEqual(stops, DEFAULT_STOPS.map((s) => ({position: s.position, rgb: [...s.rgb]})));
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
