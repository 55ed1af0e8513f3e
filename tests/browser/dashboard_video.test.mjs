// The video windows in headless Chromium against the real server: the overlay's readout is the
// distance of the very frame on screen (checked against a stream this test reads itself), the
// marker sits on that frame's nearest pixel, opacity 0 vs 1 changes the pixels drawn, the
// proximity alarm, the thin link's lower bandwidth, a 401 on the stream, the range dragged on the
// legend and the keys. Prints the figures for the note: page load to first frame, video bytes/s.
// Env: ROVDEPTH_BIN (the server binary), ARTIFACT_DIR (screenshots; default beside the binary).
import assert from 'node:assert/strict';
import test, {after, before} from 'node:test';

import {openBrowser, screenshot as saveScreenshot, startServer} from './harness.mjs';

const PILOT_TOKEN = 'pilot-video-test-0123456789abcdef';

let server;
let browser;
let page;

const screenshot = (name) => saveScreenshot(page, name);
const text = async (selector) => (await page.locator(selector).innerText()).trim();

async function patchParams(body) {
  const response = await fetch(new URL('api/v1/params', server.url), {
    method: 'PATCH',
    headers: {
      'Content-Type': 'application/merge-patch+json',
      Authorization: `Bearer ${PILOT_TOKEN}`,
    },
    body: JSON.stringify(body),
  });
  const answer = await response.json();
  assert.equal(response.status, 200, `PATCH ${JSON.stringify(body)}: ${JSON.stringify(answer)}`);
  return answer;
}

async function getParams() {
  const response = await fetch(new URL('api/v1/params', server.url));
  assert.equal(response.status, 200);
  const body = await response.json();
  return body.params ?? body;
}

/**
 * Reads the overlay stream itself for `ms` and returns Map(sequence → {mm, pixel}) from the part
 * headers, found with a plain pattern over the raw bytes (not with the page's parser).
 */
async function streamHeaders(ms, query = '') {
  const abort = new AbortController();
  const response = await fetch(new URL(`stream/overlay.mjpg${query}`, server.url), {signal: abort.signal});
  assert.equal(response.status, 200);
  const reader = response.body.getReader();
  const decoder = new TextDecoder('latin1');
  const parts = new Map();
  let tail = '';
  const timer = setTimeout(() => abort.abort(), ms);
  try {
    for (;;) {
      const {done, value} = await reader.read();
      if (done) break;
      const textChunk = tail + decoder.decode(value);
      for (const match of textChunk.matchAll(/--rovdepthframe\r\n((?:[^\r\n]+\r\n)+)\r\n/g)) {
        const headers = Object.fromEntries(match[1].split('\r\n').filter(Boolean).map((line) => {
          const colon = line.indexOf(':');
          return [line.slice(0, colon).toLowerCase(), line.slice(colon + 1).trim()];
        }));
        parts.set(Number(headers['x-frame-sequence']), {
          mm: headers['x-nearest-surface-mm'] === undefined ? null : Number(headers['x-nearest-surface-mm']),
          pixel: headers['x-nearest-surface-pixel'] ?? null,
        });
      }
      // Keep enough to complete a header block cut by the chunk boundary.
      tail = textChunk.slice(-600);
    }
  } catch (error) {
    if (error.name !== 'AbortError') throw error;
  } finally {
    clearTimeout(timer);
  }
  return parts;
}

/** The overlay's frame on screen and its readout, read in one task of the page. */
function shownFrame() {
  return page.evaluate(() => {
    const canvas = document.getElementById('stream');
    const marker = document.querySelector('[data-window="overlay"] .vw-marker');
    const number = (value) => (value === undefined || value === '' ? null : Number(value));
    const box = canvas.getBoundingClientRect();
    const point = marker.getBoundingClientRect();
    return {
      sequence: number(canvas.dataset.sequence),
      headerMm: number(canvas.dataset.nearestMm),
      headerPixel: canvas.dataset.nearestPixel || null,
      imageSize: canvas.dataset.imageSize,
      framesDrawn: Number(canvas.dataset.framesDrawn ?? 0),
      canvasBox: {left: box.left, top: box.top, width: box.width, height: box.height},
      marker: marker.hidden ? null : {x: point.left, y: point.top},
      number: document.getElementById('distance-number').textContent,
      unit: document.getElementById('distance-unit').textContent,
      shownSequence: document.getElementById('distance-sequence').textContent,
      current: !document.getElementById('readout').classList.contains('untrusted'),
      why: `${document.getElementById('video-state-title').textContent} ${document.getElementById('video-state-detail').textContent}`,
    };
  });
}

async function waitForCurrentReading(timeoutMs = 60000) {
  const deadline = Date.now() + timeoutMs;
  let shown;
  do {
    shown = await shownFrame();
    if (shown.current && shown.headerMm !== null) return shown;
    await page.waitForTimeout(100);
  } while (Date.now() < deadline);
  assert.fail(`no current reading on the overlay within ${timeoutMs} ms: ${JSON.stringify(shown)}`);
}

/** Waits until `count` more frames have been drawn on the overlay's canvas. */
async function waitForFrames(count, timeoutMs = 90000) {
  const start = (await shownFrame()).framesDrawn;
  await page.waitForFunction(
      ([start, count]) => Number(document.getElementById('stream').dataset.framesDrawn) >= start + count,
      [start, count], {timeout: timeoutMs});
}

/** Mean saturation (max − min channel, 0..1) and the mean RGB of the overlay's canvas. */
function canvasColours() {
  return page.evaluate(() => {
    const canvas = document.getElementById('stream');
    const small = document.createElement('canvas');
    small.width = 160;
    small.height = 120;
    const context = small.getContext('2d', {willReadFrequently: true});
    context.drawImage(canvas, 0, 0, small.width, small.height);
    const data = context.getImageData(0, 0, small.width, small.height).data;
    let saturation = 0;
    const pixels = [];
    for (let i = 0; i < data.length; i += 4) {
      const [r, g, b] = [data[i], data[i + 1], data[i + 2]];
      saturation += (Math.max(r, g, b) - Math.min(r, g, b)) / 255;
      pixels.push(r, g, b);
    }
    return {saturation: saturation / (data.length / 4), pixels};
  });
}

before(async () => {
  server = await startServer(
      {env: {ROVDEPTH_PILOT_TOKEN: PILOT_TOKEN, ROVDEPTH_OBSERVER_TOKEN: undefined}});
  // Five test runs share two cores: the dive renders slowly. Lenient limits keep its frames
  // "current", so that what is tested here (readout, marker, alarm) is not hidden by NO SIGNAL.
  await patchParams({staleness: {stereo_limit_ms: 30000, arm_limit_ms: 10000}});
  browser = await openBrowser();
  page = browser.page;
  await page.goto(`${server.url}?layout=control`);
  await page.waitForFunction(
      () => Number(document.getElementById('stream')?.dataset.framesDrawn) > 0, null,
      {timeout: 60000});
  const firstFrameMs = await page.locator('#stream').getAttribute('data-first-frame-ms');
  console.log(`FIGURE page load to first overlay frame drawn: ${firstFrameMs} ms`);
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

test('an anonymous viewer sees the overlay controls disabled, with the reason', async () => {
  await page.waitForFunction(() => window.rovdepth.ctx.session?.canWrite === false, null, {timeout: 10000});
  await page.waitForFunction(
      () => document.querySelector('[data-window="overlay"] .ow-alpha-input').disabled, null,
      {timeout: 3000});
  const reason = await page.evaluate(() => window.rovdepth.ctx.session.readOnlyReason);
  assert.ok(reason, 'the session names why it may not write');
  assert.equal(await text('#overlay-readonly'), `read-only: ${reason}`);
  assert.equal(
      await page.locator('[data-window="overlay"] .legend-handle[data-role="max"]').getAttribute('aria-disabled'),
      'true');
  // A key does not send anything either: the parameters stay as they were.
  const before = (await getParams()).overlay.alpha;
  await page.keyboard.press(']');
  await page.waitForTimeout(500);
  assert.equal((await getParams()).overlay.alpha, before);
  assert.match(await text('[data-window="overlay"] .ow-message'), /^Read-only: /);
});

test('the readout shows the distance and the sequence of the part on screen', async () => {
  await waitForCurrentReading();
  // This test's own connection sees the same frames (latest frame wins: each may skip some).
  const headersPromise = streamHeaders(6000);
  const samples = [];
  for (let i = 0; i < 25; i++) {
    await page.waitForTimeout(200);
    samples.push(await shownFrame());
  }
  const headers = await headersPromise;
  assert.ok(headers.size >= 2, `the test's own stream got ${headers.size} parts`);
  let matched = 0;
  for (const shown of samples) {
    assert.equal(shown.shownSequence, `frame #${shown.sequence}`, 'the sequence beside the number');
    assert.equal(shown.number, String(Math.round(shown.headerMm)), 'the number is the frame\'s header');
    assert.equal(shown.unit, 'mm');
    const truth = headers.get(shown.sequence);
    if (!truth) continue;
    matched++;
    assert.equal(shown.headerMm, truth.mm, `frame ${shown.sequence}: the page's header vs the stream's`);
    assert.equal(shown.headerPixel, truth.pixel);
  }
  assert.ok(matched >= 2, `only ${matched} of ${samples.length} frames shown were also read by the test (${[...headers.keys()]})`);
  await screenshot('video_overlay.png');
});

test('the marker sits on the nearest pixel of the frame on screen', async () => {
  const shown = await waitForCurrentReading();
  assert.ok(shown.headerPixel, 'the frame names its nearest pixel');
  assert.ok(shown.marker, 'the marker is shown on a current frame');
  const [u, v] = shown.headerPixel.split(',').map(Number);
  const [width, height] = shown.imageSize.split('x').map(Number);
  // object-fit: contain — the image is scaled to fit and centred in the canvas's box.
  const box = shown.canvasBox;
  const scale = Math.min(box.width / width, box.height / height);
  const expected = {
    x: box.left + (box.width - width * scale) / 2 + (u + 0.5) * scale,
    y: box.top + (box.height - height * scale) / 2 + (v + 0.5) * scale,
  };
  assert.ok(
      Math.abs(shown.marker.x - expected.x) < 1.5 && Math.abs(shown.marker.y - expected.y) < 1.5,
      `marker at ${JSON.stringify(shown.marker)}, pixel ${u},${v} is at ${JSON.stringify(expected)}`);
});

test('opacity 0 shows the camera image, 1 the colours: the pixels drawn differ', async () => {
  const original = (await getParams()).overlay.alpha;
  try {
    const measure = async (alpha) => {
      const {applies_from_frame: from} = await patchParams({overlay: {alpha}});
      await page.waitForFunction(
          (alpha) => document.querySelector('[data-window="overlay"] .ow-alpha-value').textContent === alpha.toFixed(2),
          alpha, {timeout: 30000});
      // Frames captured before the change may still be on their way: wait for one the server
      // says has the new alpha (the PATCH's applies_from_frame), then one more.
      await page.waitForFunction(
          (from) => Number(document.getElementById('stream').dataset.sequence) >= from, from,
          {timeout: 60000});
      await waitForFrames(1);
      const colours = await canvasColours();
      await screenshot(`video_alpha_${alpha}.png`);
      return colours;
    };
    const camera = await measure(0);
    const colours = await measure(1);
    let difference = 0;
    for (let i = 0; i < camera.pixels.length; i++) difference += Math.abs(camera.pixels[i] - colours.pixels[i]);
    difference /= camera.pixels.length;
    console.log(`alpha 0: saturation ${camera.saturation.toFixed(3)}; alpha 1: ${
        colours.saturation.toFixed(3)}; mean |difference| ${difference.toFixed(1)} of 255`);
    assert.ok(colours.saturation > camera.saturation + 0.15,
              `saturation ${camera.saturation} at alpha 0 vs ${colours.saturation} at 1`);
    assert.ok(difference > 20, `mean difference ${difference}`);
  } finally {
    await patchParams({overlay: {alpha: original}});
  }
});

test('the proximity alarm shows when its threshold is above the current distance', async () => {
  const overlay = page.locator('[data-window="overlay"]');
  try {
    await patchParams({nearest_surface: {alarm_distance_mm: 5000}});
    // Read in one task: on a loaded machine a reading may stop being current (and the alarm
    // with it, rightly) between two reads. The new threshold's alarm: the default one (50 mm)
    // may already be on while the tool is near the amphora.
    const shown = await page.waitForFunction(() => {
      const root = document.querySelector('[data-window="overlay"]');
      const banner = root.querySelector('.vw-alarm-banner');
      const line = document.getElementById('distance-alarm').textContent;
      const border = parseFloat(getComputedStyle(root.querySelector('.vw-stage')).borderTopWidth);
      return root.classList.contains('alarm') && !banner.hidden && line.endsWith('under 5000 mm') ?
          {line, banner: banner.textContent, border, number: document.getElementById('distance-number').textContent} :
          null;
    }, null, {timeout: 30000}).then((handle) => handle.jsonValue());
    assert.match(shown.line, /^PROXIMITY — \d+ mm, under 5000 mm$/);
    assert.equal(shown.line, `PROXIMITY — ${shown.number} mm, under 5000 mm`);
    assert.equal(shown.banner, shown.line);
    assert.ok(shown.border >= 6, `the alarm border is ${shown.border} px`);
    await screenshot('video_alarm.png');
  } finally {
    await patchParams({nearest_surface: {alarm_distance_mm: 0}});
  }
  // Off once the page has the new threshold (a reading that merely stopped being current
  // would say "alarm under 5000 mm").
  await page.waitForFunction(
      () => !document.querySelector('[data-window="overlay"]').classList.contains('alarm') &&
          document.getElementById('distance-alarm').textContent === 'proximity alarm off',
      null, {timeout: 30000});
  assert.equal(await overlay.locator('.vw-alarm-banner').isHidden(), true);
});

test('the thin link asks for smaller, fewer frames and lowers the video bytes per second', async () => {
  const videoRate = () => page.evaluate(() => window.rovdepth.ctx.meter.rates().video);
  // The meter averages over 5 s: measure after 6 s in each mode.
  await page.waitForTimeout(6000);
  const normal = await videoRate();
  await page.locator('#thin-link').check();
  try {
    await page.waitForFunction(
        () => document.getElementById('stream').dataset.imageSize === '640x480', null,
        {timeout: 20000});
    await page.waitForTimeout(6000);
    const thin = await videoRate();
    console.log(`FIGURE video bytes/s: normal ${Math.round(normal)}, thin ${Math.round(thin)}`);
    assert.ok(normal > 0, 'video arrives in normal mode');
    assert.ok(thin < normal * 0.6, `thin ${thin} B/s vs normal ${normal} B/s`);
    assert.equal(await page.locator('[data-window="overlay"] .vw-thin').isVisible(), true);
  } finally {
    await page.locator('#thin-link').uncheck();
  }
  await page.waitForFunction(
      () => document.getElementById('stream').dataset.imageSize === '1280x960', null,
      {timeout: 20000});
});

test('signed in as pilot: dragging the far end and the keys change the parameters', async () => {
  const outcome = await page.evaluate((token) => window.rovdepth.ctx.signIn(token), PILOT_TOKEN);
  assert.equal(outcome.ok, true, JSON.stringify(outcome));
  await page.waitForFunction(
      () => !document.querySelector('[data-window="overlay"] .ow-alpha-input').disabled, null,
      {timeout: 10000});
  const start = (await getParams()).overlay;
  try {
    // Drag the far-end handle to the middle of the scale: max becomes the middle of the range.
    const barLocator = page.locator('[data-window="overlay"] .legend-bar');
    const handle = await page.locator('[data-window="overlay"] .legend-handle[data-role="max"]').boundingBox();
    await page.mouse.move(handle.x + handle.width / 2, handle.y + handle.height / 2);
    await page.mouse.down();
    for (let i = 1; i <= 10; i++) {
      // Where the bar is now (the page may have moved under the pointer).
      const bar = await barLocator.boundingBox();
      await page.mouse.move(handle.x + handle.width / 2, bar.y + bar.height * (1 - 0.05 * i));
    }
    await page.mouse.up();
    const expectedMax = Math.round(start.min_distance_mm + 0.5 * (start.max_distance_mm - start.min_distance_mm));
    let overlay;
    const deadline = Date.now() + 10000;
    do {
      overlay = (await getParams()).overlay;
      if (Math.abs(overlay.max_distance_mm - expectedMax) <= 0.02 * start.max_distance_mm) break;
      await page.waitForTimeout(200);
    } while (Date.now() < deadline);
    assert.ok(Math.abs(overlay.max_distance_mm - expectedMax) <= 0.02 * start.max_distance_mm,
              `max ${overlay.max_distance_mm} mm after the drag, expected about ${expectedMax}`);
    assert.equal(overlay.min_distance_mm, start.min_distance_mm, 'the other end stays');
    // The legend follows the server.
    await page.waitForFunction(
        (max) => document.querySelector('[data-window="overlay"] .legend-tick[data-role="max"] .legend-mm').textContent === `${Math.round(max)} mm`,
        overlay.max_distance_mm, {timeout: 30000});

    // ']' raises the opacity by 0.1; '=' the far end by 10 %.
    const alpha = overlay.alpha;
    await page.locator('body').press(']');
    await page.locator('body').press('=');
    const wanted = {alpha: Math.min(1, Math.round((alpha + 0.1) * 10) / 10), max: Math.round(overlay.max_distance_mm * 1.1)};
    let after;
    const keyDeadline = Date.now() + 10000;
    do {
      after = (await getParams()).overlay;
      if (after.alpha === wanted.alpha && after.max_distance_mm === wanted.max) break;
      await page.waitForTimeout(200);
    } while (Date.now() < keyDeadline);
    assert.equal(after.alpha, wanted.alpha);
    assert.equal(after.max_distance_mm, wanted.max);
  } finally {
    await patchParams({overlay: {min_distance_mm: start.min_distance_mm, max_distance_mm: start.max_distance_mm, alpha: start.alpha}});
  }
});

test('the snapshot button downloads the overlay JPEG, the distance PNG and the cloud PLY', async () => {
  const message = () => text('[data-window="overlay"] .ow-message');
  let downloads = [];
  const collect = (download) => downloads.push(download);
  page.on('download', collect);
  try {
    // A loaded machine may make no cloud within the server's 2 s (503, named in the window):
    // the pilot would press again, and so does the test, up to three times.
    for (let attempt = 1; attempt <= 3; attempt++) {
      downloads = [];
      await page.locator('[data-window="overlay"] .ow-snapshot').click();
      await page.waitForFunction(
          () => /^Snapshot: saved /.test(document.querySelector('[data-window="overlay"] .ow-message').textContent),
          null, {timeout: 60000});
      const said = await message();
      if (!/failed/.test(said)) break;
      assert.match(said, /failed (\w+ \(HTTP 503: [^)]+\)(, )?)+$/, 'only a busy server is a reason to try again');
      console.log(`snapshot attempt ${attempt}: ${said}`);
    }
    const deadline = Date.now() + 10000;
    while (downloads.length < 3 && Date.now() < deadline) await page.waitForTimeout(100);
  } finally {
    page.off('download', collect);
  }
  const names = downloads.map((d) => d.suggestedFilename());
  assert.equal(names.length, 3, `downloads: ${names}; the window says "${await message()}"`);
  assert.match(names[0], /^overlay-\d+\.jpg$/);
  assert.match(names[1], /^distance-\d+\.png$/);
  assert.match(names[2], /^cloud-\d+\.ply$/);
  const {readFile} = await import('node:fs/promises');
  const [jpeg, png, ply] = await Promise.all(downloads.map(async (d) => readFile(await d.path())));
  assert.deepEqual([...jpeg.subarray(0, 3)], [0xff, 0xd8, 0xff], 'a JPEG');
  assert.equal(png.subarray(1, 4).toString('latin1'), 'PNG');
  assert.equal(ply.subarray(0, 4).toString('latin1'), 'ply\n');
  assert.equal(await message(), `Snapshot: saved ${names.join(', ')}`);
});

test('a stream that answers 401 shows SIGN IN on the video and is not asked again', async () => {
  const other = await browser.context.newPage();
  let requests = 0;
  try {
    await other.route('**/stream/overlay.mjpg*', (route) => {
      requests++;
      return route.fulfill({
        status: 401,
        contentType: 'application/json',
        body: JSON.stringify({error: {status: 401, code: 'unauthorized', message: 'sign in'}}),
      });
    });
    await other.goto(`${server.url}?layout=fine`);
    await other.waitForFunction(
        () => document.getElementById('video-state-title')?.textContent === 'SIGN IN', null,
        {timeout: 20000});
    assert.equal(await other.locator('#video-state-detail').innerText(), 'to see the video');
    assert.equal(await other.locator('#distance-number').innerText(), '—');
    await other.waitForTimeout(2000);  // four times the first back-off
    assert.equal(requests, 1, 'a refusal is not retried');
    await saveScreenshot(other, 'video_signin.png');
  } finally {
    await other.close();
  }
});
