// The Calibrate window in headless Chromium against the real server fed with opencv-doc's
// chessboard pairs (source.type files, 640x480): opened from the window menu, it draws the board
// the server detects over the left video (54 corner dots and the outline, where the server says
// they are), the pilot captures views with its button, runs Zhang and sees the progress and the
// residuals per view, drops one, applies; the observer sees the same window with every button
// disabled and the reason, and the page writes nothing. Skipped (77) without opencv-doc.
import assert from 'node:assert/strict';
import {existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync, symlinkSync, writeFileSync} from 'node:fs';
import {tmpdir} from 'node:os';
import path from 'node:path';
import {after, before, test} from 'node:test';

import {pollUntil} from '../integration/http_client.mjs';
import {openSignedInBrowser, REPO, screenshot, startServer} from './harness.mjs';

const DATA = '/usr/share/doc/opencv-doc/examples/data';
const PAIRS = [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14].map((n) => String(n).padStart(2, '0'));
if (!PAIRS.every((n) => existsSync(`${DATA}/left${n}.jpg`) && existsSync(`${DATA}/right${n}.jpg`))) {
  console.log(`# skipped: opencv-doc's chessboard pairs are not in ${DATA}`);
  process.exit(77);
}
const PILOT_TOKEN = 'pilot-calibrate-test-0123456789abcdef';
const OBSERVER_TOKEN = 'observer-calibrate-test-0123456789abcdef';
const WRITE_METHODS = new Set(['PATCH', 'PUT', 'POST', 'DELETE']);

let dir;
let server;

function filesConfig() {
  const diveFile = path.join(REPO, 'config/synthetic-dive.json');
  const config = JSON.parse(readFileSync(diveFile, 'utf8'));
  config.arm = path.resolve(path.dirname(diveFile), config.arm);
  const guess = {fx_px: 500, fy_px: 500, cx_px: 320, cy_px: 240, skew: 0, k1: 0, k2: 0, p1: 0, p2: 0, k3: 0};
  config.rig = {image_width_px: 640, image_height_px: 480, left: guess, right: {...guess},
                right_from_left: {rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], translation_mm: [-80, 0, 0]}};
  // Each pair held for 1 s (4 frames at 4 fps): time to see it drawn and capture it.
  const frames = path.join(dir, 'frames');
  mkdirSync(frames);
  for (const n of PAIRS) {
    for (let r = 0; r < 4; ++r) {
      symlinkSync(`${DATA}/left${n}.jpg`, path.join(frames, `left_${n}_${r}.jpg`));
      symlinkSync(`${DATA}/right${n}.jpg`, path.join(frames, `right_${n}_${r}.jpg`));
    }
  }
  config.source = {type: 'files', left: `${frames}/left_*.jpg`, right: `${frames}/right_*.jpg`, fps: 4, loop: true};
  config.matcher = {type: 'sgbm', sgbm: {...config.matcher.sgbm, disp_max: 63, threads: 1}};
  const file = path.join(dir, 'config.json');
  writeFileSync(file, JSON.stringify(config, null, 1));
  return file;
}

async function api(method, route, body, token = PILOT_TOKEN) {
  const response = await fetch(new URL(route, server.url), {
    method,
    headers: {authorization: `Bearer ${token}`, ...(body === undefined ? {} : {'content-type': 'application/json'})},
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await response.text();
  return {status: response.status, body: text ? JSON.parse(text) : null};
}

/** Signs in with `token` and opens the Calibrate window alone, from the window menu. */
async function openCalibrate(token) {
  const opened = await openSignedInBrowser(server.url, token);
  const {page} = opened;
  await page.evaluate(() => {
    for (const id of window.rovdepth.dock.openWindows()) window.rovdepth.dock.close(id);
  });
  await page.locator('#windows-button').click();
  await page.locator('[data-window-toggle="calibrate"]').click();
  await page.locator('[data-window="calibrate"] button[name="capture"]').waitFor({state: 'attached', timeout: 15000});
  return opened;
}

before(async () => {
  dir = mkdtempSync(path.join(tmpdir(), 'rovdepth-browser-calibrate-'));
  server = await startServer({args: ['--config', filesConfig()],
                              env: {ROVDEPTH_PILOT_TOKEN: PILOT_TOKEN, ROVDEPTH_OBSERVER_TOKEN: OBSERVER_TOKEN}});
});

after(async () => {
  await server?.stop();
  rmSync(dir, {recursive: true, force: true});
});

test('pilot: the detection drawn on the video; capture, run with progress, residuals, drop, apply', async () => {
  const {page, close} = await openCalibrate(PILOT_TOKEN);
  try {
    const panel = page.locator('[data-window="calibrate"]');
    // The board drawn: 54 dots where the server's rectified corners are, the outline around them.
    await page.waitForFunction(() => document.querySelector('[data-window="calibrate"] .calib-overlay')
        ?.dataset.corners === '54', null, {timeout: 20000});
    await panel.locator('.vw-canvas[data-sequence]').waitFor({state: 'attached', timeout: 20000});
    const drawn = await page.evaluate(() => {
      const svg = document.querySelector('[data-window="calibrate"] .calib-overlay');
      const box = svg.getBoundingClientRect();
      const circle = svg.querySelector('circle');
      const dot = circle.getBoundingClientRect();
      const frame = svg.parentElement.getBoundingClientRect();  // the box of the video's image
      return {viewBox: svg.getAttribute('viewBox'), outline: svg.querySelector('polygon').getAttribute('points'),
              width: box.width, height: box.height, frame: {width: frame.width, height: frame.height},
              dot: {x: dot.x + dot.width / 2 - box.x, y: dot.y + dot.height / 2 - box.y},
              pixel: {u: Number(circle.getAttribute('cx')), v: Number(circle.getAttribute('cy'))}};
    });
    assert.equal(drawn.viewBox, '0 0 640 480');
    assert.equal(drawn.outline.split(' ').length, 4);
    assert.ok(drawn.width > 100 && Math.abs(drawn.width / drawn.height - 4 / 3) < 0.02, JSON.stringify(drawn));
    // Over the image exactly: a dot at pixel (u, v) is drawn at (u, v) of the image's box.
    assert.ok(Math.abs(drawn.width - drawn.frame.width) < 1 && Math.abs(drawn.height - drawn.frame.height) < 1);
    assert.ok(Math.abs(drawn.dot.x - drawn.pixel.u * drawn.width / 640) < 1.5, JSON.stringify(drawn));
    assert.ok(Math.abs(drawn.dot.y - drawn.pixel.v * drawn.height / 480) < 1.5, JSON.stringify(drawn));
    const corner = (await api('GET', 'api/v1/calibration')).body.detection.left_rectified;
    assert.equal(corner.length, 54);
    await screenshot(page, 'dashboard_calibrate_detection.png');

    // The board's size from the form: the server's board shown, a wrong size set (the board is
    // then not found), a size out of the field's range held back by the browser, and the right
    // size set back.
    const cols = panel.locator('input[name="cols"]');
    const square = panel.locator('input[name="square_mm"]');
    assert.equal(await cols.inputValue(), '9');
    assert.equal(await square.inputValue(), '25');
    async function setColumns(count, cornersDrawn) {
      await cols.fill(String(count));
      await panel.locator('button[name="board"]').click();
      await pollUntil(() => api('GET', 'api/v1/calibration'), (got) => got.body.board.cols === count,
                      `the board set to ${count}x6`, {timeoutMs: 10000});
      await page.waitForFunction((drawn) => document.querySelector('[data-window="calibrate"] .calib-overlay')
          ?.dataset.corners === drawn, String(cornersDrawn), {timeout: 20000});
    }
    await setColumns(8, 0);
    await square.fill('2000');
    await panel.locator('button[name="board"]').click();
    assert.equal(await square.evaluate((input) => input.validity.rangeOverflow), true);
    assert.equal((await api('GET', 'api/v1/calibration')).body.board.square_mm, 25);
    await square.fill('25');
    await setColumns(9, 54);

    // Capture a view of four different pairs with the button, each when the board is seen.
    const capture = panel.locator('button[name="capture"]');
    const sequences = new Set();
    for (let tries = 0; sequences.size < 4 && tries < 200; ++tries) {
      await page.waitForFunction(() => !document.querySelector('[data-window="calibrate"] button[name="capture"]').disabled,
                                 null, {timeout: 20000});
      // Generous: on a loaded machine the state poll and the click can each take seconds.
      const answer = page.waitForResponse((r) => r.url().endsWith('/api/v1/calibration/capture'), {timeout: 30000});
      await capture.click({timeout: 30000});
      const response = await answer;
      if (response.status() === 201) sequences.add((await response.json()).sequence);
      await page.waitForTimeout(1100);  // the next pair
    }
    assert.equal(sequences.size, 4);
    await page.waitForFunction(() => document.querySelectorAll('[data-window="calibrate"] tbody tr').length === 4,
                               null, {timeout: 10000});
    assert.ok(Number(await panel.locator('canvas[data-side="left"]').getAttribute('data-fraction')) > 0);

    await panel.locator('select[name="method"]').selectOption('zhang');
    await panel.locator('button[name="run"]').click();
    await page.waitForFunction(() => document.querySelector('[data-window="calibrate"]').dataset.run === 'done',
                               null, {timeout: 60000});
    assert.match(await panel.locator('.calib-progress-text').textContent(), /^zhang: rms 0\.\d{3} px over 4 views$/);
    const rows = await panel.locator('tbody tr').evaluateAll((trs) => trs.map((tr) => tr.innerText));
    for (const row of rows) assert.match(row, /view-\d\d\s+\d+\.\d{3} px\s+\d+\.\d{3} px\s+used/);

    const first = await panel.locator('tbody tr').first().getAttribute('data-view');
    await panel.locator(`button[data-view="${first}"]`).click();
    await page.waitForFunction(() => document.querySelectorAll('[data-window="calibrate"] tbody tr').length === 3,
                               null, {timeout: 10000});
    assert.equal((await api('GET', 'api/v1/calibration')).body.views.length, 3);

    await panel.locator('button[name="apply"]').click();
    await page.waitForFunction(() => /Applied to the running rig from frame \d+/.test(
        document.querySelector('[data-window="calibrate"] .calib-outcome').textContent), null, {timeout: 10000});
    await screenshot(page, 'dashboard_calibrate_pilot.png');
  } finally {
    await close();
  }
});

// After the pilot's case: it sees the views the pilot captured.
test('observer: the same window, read-only with the reason, and nothing written', async () => {
  const {page, close} = await openCalibrate(OBSERVER_TOKEN);
  try {
    const writes = [];
    page.on('request', (request) => {
      if (WRITE_METHODS.has(request.method()) && !request.url().endsWith('/api/v1/session'))
        writes.push(`${request.method()} ${request.url()}`);
    });
    const panel = page.locator('[data-window="calibrate"]');
    await panel.locator('.calib-readonly').waitFor({state: 'visible', timeout: 10000});
    const reason = await page.evaluate(() => window.rovdepth.ctx.session.readOnlyReason);
    assert.ok(reason);
    assert.equal(await panel.locator('.calib-readonly').textContent(), `Read-only: ${reason}`);
    // It still sees what the detector sees, and the views the pilot captured.
    await page.waitForFunction(() => document.querySelector('[data-window="calibrate"] .calib-overlay')
        ?.dataset.corners === '54', null, {timeout: 20000});
    await page.waitForFunction(() => document.querySelectorAll('[data-window="calibrate"] tbody tr').length === 3,
                               null, {timeout: 10000});
    const enabled = await panel.locator('button:not([disabled]), select:not([disabled]), input:not([disabled])').count();
    assert.equal(enabled, 0, `${enabled} controls enabled for an observer`);
    assert.equal(await panel.locator('button[name="capture"]').getAttribute('title'), reason);
    await page.waitForTimeout(1000);
    assert.deepEqual(writes, [], 'the page wrote for an observer');
    const forced = await api('POST', 'api/v1/calibration/capture', {}, OBSERVER_TOKEN);
    assert.equal(forced.status, 403);
    await screenshot(page, 'dashboard_calibrate_observer.png');
  } finally {
    await close();
  }
});
