// The pilot's overlay window in headless Chromium against the real server: live video, legend,
// the distance of the frame on screen, its rate; stale inputs visibly distrusted; a stopped
// server reported within 2 s.
// Env: ROVDEPTH_BIN (the server binary), ARTIFACT_DIR (screenshots; default beside the binary).
import assert from 'node:assert/strict';
import {mkdirSync, readFileSync} from 'node:fs';
import path from 'node:path';
import test, {after, before} from 'node:test';

import {ARTIFACTS, fileStops, legendStops, openBrowser, screenshot as saveScreenshot, startServer,} from './harness.mjs';

const SHARED = new URL('../../shared/', import.meta.url);
const colormapFile = JSON.parse(readFileSync(new URL('colormap.json', SHARED), 'utf8'));

const PILOT_TOKEN = 'pilot-page-test-0123456789abcdef';

let server;   // {process, url, exited: Promise<{code, signal}>, stderr: string[], stop}
let browser;  // {context, page, close}
let page;

async function fetchStatus() {
  const response = await fetch(new URL('api/v1/status', server.url));
  assert.equal(response.status, 200);
  return response.json();
}

const text = (selector) => page.locator(selector).innerText();
const mm = (value) => `${Math.round(value)} mm`;

const screenshot = (name) => saveScreenshot(page, name);

before(async () => {
  // Bound to loopback, where reads are open by default (access.open_reads "loopback"), with
  // no tokens from the environment: the page needs no sign-in, as before issue 8's access.
  // The pilot's token only lets the test make the frames' staleness limit lenient (first test).
  server = await startServer(
      {env: {ROVDEPTH_PILOT_TOKEN: PILOT_TOKEN, ROVDEPTH_OBSERVER_TOKEN: undefined}});
  browser = await openBrowser();
  page = browser.page;
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

/**
 * The frame the overlay window shows and its readout, read in one task of the page so that
 * they describe the same moment: {sequence, headerMm, number, unit, shownSequence, imageSize}.
 */
function shownFrame() {
  return page.evaluate(() => {
    const canvas = document.getElementById('stream');
    const seq = canvas.dataset.sequence;
    const telemetry = seq ? window.rovdepth.ctx.frameBySequence(Number(seq)) : null;
    return {
      sequence: seq === undefined || seq === '' ? null : Number(seq),
      headerMm: canvas.dataset.nearestMm === '' || canvas.dataset.nearestMm === undefined ?
          null :
          Number(canvas.dataset.nearestMm),
      telemetryMm: telemetry?.nearest_surface?.distance_mm ?? null,
      number: document.getElementById('distance-number').textContent,
      unit: document.getElementById('distance-unit').textContent,
      shownSequence: document.getElementById('distance-sequence').textContent,
      imageSize: canvas.dataset.imageSize,
      current: !document.getElementById('readout').classList.contains('untrusted'),
    };
  });
}

test('the page shows the live video, the legend range, the distance and the frame rate', async () => {
  // A loaded machine (five engineers' tests on two cores) renders the dive slowly: give the
  // frames 30 s before they count as stale, so that this test sees current ones. Staleness
  // itself is what the tests further down are about.
  const patched = await fetch(new URL('api/v1/params', server.url), {
    method: 'PATCH',
    headers: {'Content-Type': 'application/merge-patch+json', Authorization: `Bearer ${PILOT_TOKEN}`},
    body: JSON.stringify({staleness: {stereo_limit_ms: 30000, arm_limit_ms: 10000}}),
  });
  assert.equal(patched.status, 200, await patched.text());
  await page.goto(`${server.url}?layout=control`);
  // The MJPEG stream has drawn at least one full-size frame on the overlay's canvas.
  await page.waitForFunction(() => {
    const canvas = document.getElementById('stream');
    return canvas && Number(canvas.dataset.framesDrawn) > 0 && canvas.dataset.imageSize === '1280x960';
  }, null, {timeout: 30000});
  await page.waitForFunction(
      () => document.body.dataset.level !== 'waiting', null, {timeout: 10000});
  await page.waitForTimeout(600);

  const status = await fetchStatus();
  const legend = await text('#legend');
  assert.ok(
      legend.includes(mm(status.overlay.min_distance_mm)),
      `legend "${legend}" lacks the min distance`);
  assert.ok(
      legend.includes(mm(status.overlay.max_distance_mm)),
      `legend "${legend}" lacks the max distance`);
  assert.equal(
      await text('.legend-tick[data-role="min"] .legend-mm'), mm(status.overlay.min_distance_mm));
  assert.equal(
      await text('.legend-tick[data-role="max"] .legend-mm'), mm(status.overlay.max_distance_mm));

  // The readout is the server's nearest-surface distance of the frame on screen, in whole
  // millimetres, with that frame's sequence beside it; the server reports the same distance for
  // that frame on telemetry. (dashboard_video checks the headers against a stream of its own.)
  let shown;
  const deadline = Date.now() + 60000;
  do {
    shown = await shownFrame();
    if (shown.current && shown.headerMm !== null && shown.telemetryMm !== null) break;
    await page.waitForTimeout(100);
  } while (Date.now() < deadline);
  assert.ok(shown.current, `the readout never became current: ${JSON.stringify(shown)}`);
  assert.equal(typeof shown.headerMm, 'number', 'the dive always has a reading');
  assert.equal(shown.number, String(Math.round(shown.headerMm)));
  assert.equal(shown.unit, 'mm');
  assert.equal(shown.shownSequence, `frame #${shown.sequence}`);
  assert.ok(
      Math.abs(shown.headerMm - shown.telemetryMm) <= 0.051,
      `frame ${shown.sequence}: header ${shown.headerMm} mm, telemetry ${shown.telemetryMm} mm`);
  assert.match(await text('[data-window="overlay"] .vw-fps'), /^\d+\.\d fps$/);
  // Connected: waited for, not read once (one status answer past the page's 1 s limit on a busy
  // machine rightly shows CONNECTION LOST until the next one).
  await page.waitForFunction(
      () => document.getElementById('alert-title').textContent !== 'CONNECTION LOST', null,
      {timeout: 10000});
  await screenshot('pilot.png');
});

test('the legend is drawn with the stops of shared/colormap.json', async () => {
  const {overlay} = await fetchStatus();
  assert.equal(overlay.colormap, 'rainbow', 'the synthetic dive starts with the rainbow map');
  const {gradient, stops} = await legendStops(page);
  assert.deepEqual(stops, fileStops(colormapFile, overlay.colormap), gradient);
  assert.equal(await text('.legend-map'), 'rainbow');
  // The page asks for no sign-in where reads are open, and says so.
  assert.equal(await page.locator('#signin').isHidden(), true);
  assert.equal(await text('#access-text'), 'open to anyone');
  // Near (the first stop) is drawn at the top of the vertical bar.
  assert.match(
      gradient, /^linear-gradient\(rgb/, 'the gradient should run top (near) to bottom (far)');
});

/**
 * Serves the real server's status to the page with `patch(status)` applied. The frame sequence
 * is advanced on every answer, so that only the patched condition is seen, whatever pace the
 * server keeps on a loaded machine (a slow one stops its sequence, which is NO SIGNAL too).
 */
let patchedSequence = 1e6;
async function patchStatus(patch) {
  await page.route('**/api/v1/status', async (route) => {
    const response = await route.fetch();
    const status = await response.json();
    status.frame.sequence = ++patchedSequence;
    patch(status);
    await route.fulfill({response, json: status});
  });
}
async function unpatchStatus() {
  await page.unrouteAll({behavior: 'wait'});
}
/** Waits until the top banner reads `title` with a detail matching the regular expression. */
async function waitForAlert(title, detail) {
  await page.waitForFunction(([title, source]) => {
    const shown = document.getElementById('alert-title').textContent;
    return shown === title &&
        new RegExp(source).test(document.getElementById('alert-detail').textContent);
  }, [title, detail.source], {timeout: 8000});  // generous: a loaded machine answers slowly
}
const currentInputs = (s) => Object.assign(
    s.fresh, {stereo: true, arm: true, stereo_age_ms: 100, arm_age_ms: 10, arm_offset_ms: 10});

test('an old arm pose strikes the distance and says STALE with its age', async () => {
  await patchStatus((s) => {
    Object.assign(
        s.fresh,
        {stereo: true, stereo_age_ms: 100, arm: false, arm_age_ms: 812, arm_offset_ms: null});
    s.nearest_surface_mm = 142;
  });
  try {
    await waitForAlert('STALE', /^arm pose 0\.8 s old$/);
    assert.equal(
        await page.locator('#readout').evaluate((e) => e.classList.contains('untrusted')), true);
    assert.match(await text('#distance-state'), /NOT CURRENT/i);
    const style = await page.locator('#distance-number')
                      .evaluate((e) => getComputedStyle(e).textDecorationLine);
    assert.equal(style, 'line-through');
    await screenshot('pilot_stale.png');
  } finally {
    await unpatchStatus();
  }
});

test('an old stereo frame says NO SIGNAL and greys the video; joints outside limits warn', async () => {
  await patchStatus((s) => Object.assign(s.fresh, {stereo: false, stereo_age_ms: 2300}));
  try {
    await waitForAlert('NO SIGNAL', /^stereo frame 2\.\d s old$/);
    assert.equal(
        await page.evaluate(() => document.body.classList.contains('untrusted')), true);
    // The video says so too, and its picture is greyed.
    await page.waitForFunction(
        () => document.getElementById('video-state-title').textContent === 'NO SIGNAL', null,
        {timeout: 3000});
    // The grey fades in over 0.2 s (a CSS transition): wait for it to end, not for one sample of it.
    await page.waitForFunction(
        () => /grayscale\(1\)/.test(getComputedStyle(document.getElementById('stream')).filter),
        null, {timeout: 3000});
    assert.match(await text('#distance-state'), /NOT CURRENT — no signal/);
  } finally {
    await unpatchStatus();
  }

  await patchStatus((s) => {
    currentInputs(s);
    s.joints_deg = [-30, 35, 22, 90, 45];
    s.joints_outside_limits = [1];
  });
  try {
    await waitForAlert('JOINT LIMITS', /J2 outside its limits/);
    // A warning: the distance stays current.
    await page.waitForFunction(
        () => !document.getElementById('readout').classList.contains('untrusted'), null,
        {timeout: 3000});
  } finally {
    await unpatchStatus();
  }
});

test(
    'a narrow (phone) viewport stacks the readout above the video without sideways scrolling',
    async () => {
      await page.setViewportSize({width: 390, height: 844});
      try {
        await page.waitForTimeout(500);
        const layout = await page.evaluate(
            () => ({
              overflow: document.scrollingElement.scrollWidth - window.innerWidth,
              readoutBottom: document.getElementById('readout').getBoundingClientRect().bottom,
              videoTop: document.getElementById('stream').getBoundingClientRect().top,
            }));
        assert.ok(layout.overflow <= 0, `page is ${layout.overflow} px wider than the viewport`);
        assert.ok(
            layout.readoutBottom <= layout.videoTop,
            `the distance readout (bottom ${layout.readoutBottom}) should come before the video (top ${layout.videoTop})`);
        mkdirSync(ARTIFACTS, {recursive: true});
        await page.screenshot({path: path.join(ARTIFACTS, 'pilot_narrow.png'), fullPage: true});
      } finally {
        await page.setViewportSize({width: 1600, height: 900});
      }
    });

test('stopping the server shows CONNECTION LOST within 2 s', async () => {
  await page.waitForFunction(
      () => document.getElementById('alert-title').textContent !== 'CONNECTION LOST');
  const stoppedAt = Date.now();
  server.process.kill('SIGTERM');
  await page.waitForFunction(
      () => document.getElementById('alert-title').textContent === 'CONNECTION LOST', null,
      {timeout: 2000});
  const elapsedMs = Date.now() - stoppedAt;
  console.log(`CONNECTION LOST shown ${elapsedMs} ms after SIGTERM`);
  assert.equal(
      await page.evaluate(() => document.getElementById('readout').classList.contains('untrusted')),
      true);
  await screenshot('pilot_connection_lost.png');
  // SIGTERM is a clean stop (README): exit code 0, not death by the signal.
  const {code, signal} = await server.exited;
  assert.equal(signal, null, `server died of ${signal}\n${server.stderr.join('\n')}`);
  assert.equal(code, 0, `server exited with ${code}\n${server.stderr.join('\n')}`);
});
