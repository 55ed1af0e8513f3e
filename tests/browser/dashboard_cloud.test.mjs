// The 3-D view window in headless Chromium (WebGL on SwiftShader) against the real server: the
// canvas shows the cloud, every decoded point is drawn, the preset views change the picture,
// the thin link switches the socket to thin, a server that needs a role says "sign in"; and the
// figures for the note (clouds drawn per second, the page's CPU, bytes per second).
// Env: ROVDEPTH_BIN (the server binary), ARTIFACT_DIR (screenshots; default beside the binary).
import assert from 'node:assert/strict';
import {mkdirSync, mkdtempSync, readdirSync, readFileSync, rmSync, writeFileSync} from 'node:fs';
import {tmpdir} from 'node:os';
import path from 'node:path';
import test, {after, before} from 'node:test';

import {chromium} from 'playwright-core';
import {PNG} from 'pngjs';

import {ARTIFACTS, REPO, startServer} from './harness.mjs';

// harness.openBrowser() starts Chromium with --disable-gpu; WebGL needs SwiftShader instead.
const CHROMIUM_ARGS = [
  '--headless=new', '--no-sandbox', '--disable-quic', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
  '--ignore-gpu-blocklist',
];
const CANVAS = '[data-window="cloud"] canvas';
const FIGURES = {};

let server;
let browser;
let page;
const received = new Map();  // sequence → {count, decimation} of every cloud message received
const sent = [];             // text messages the page sent on the cloud socket
let lastMessage = null;      // the latest binary cloud message, as received
const cloudSockets = [];     // every cloud socket the page opened (Playwright WebSocket)

async function openBrowser() {
  const userDataDir = mkdtempSync(path.join(tmpdir(), 'rovdepth-chromium-'));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: process.env.CHROMIUM_BIN || '/usr/bin/chromium',
    args: CHROMIUM_ARGS,
    viewport: {width: 1600, height: 900},
  });
  const close = async () => {
    await context.close();
    rmSync(userDataDir, {recursive: true, force: true});
  };
  browserRootPid = findBrowserPid(userDataDir);
  const first = context.pages()[0] ?? (await context.newPage());
  first.on('pageerror', (error) => console.log(`page error: ${error.message}`));
  return {context, page: first, close};
}

/** Records the cloud socket's traffic: the header of each binary message, each text sent. */
function watchCloudSocket(target) {
  target.on('websocket', (socket) => {
    if (!socket.url().endsWith('/ws/v1/cloud')) return;
    cloudSockets.push(socket);
    socket.on('framereceived', ({payload}) => {
      if (typeof payload === 'string' || payload.length < 400) return;
      const view = new DataView(payload.buffer, payload.byteOffset, payload.byteLength);
      lastMessage = payload;
      received.set(Number(view.getBigUint64(8, true)),
                   {count: view.getUint32(24, true), decimation: view.getUint16(32, true), bytes: payload.length});
    });
    socket.on('framesent', ({payload}) => {
      if (typeof payload === 'string') sent.push(payload);
    });
  });
}

const dataset = () => page.locator(CANVAS).evaluate((canvas) => ({...canvas.dataset}));

async function cloudsDrawn() {
  return Number((await dataset()).cloudsDrawn ?? 0);
}

/** Waits until `more` further clouds were drawn. */
async function waitForClouds(more, timeout = 60000) {
  const start = await cloudsDrawn();
  await page.waitForFunction(
      ([selector, target]) => Number(document.querySelector(selector)?.dataset.cloudsDrawn ?? 0) >= target,
      [CANVAS, start + more], {timeout});
}

/** The canvas as RGBA pixels (saved as an artifact too). */
async function canvasPixels(name) {
  // The canvas's own pixels (its drawing buffer is preserved): a page screenshot would depend on
  // the layout around it, which moves as the alert strip above the dock grows and shrinks.
  const dataUrl = await page.locator(CANVAS).evaluate((canvas) => canvas.toDataURL('image/png'));
  const png = Buffer.from(dataUrl.slice(dataUrl.indexOf(',') + 1), 'base64');
  mkdirSync(ARTIFACTS, {recursive: true});
  writeFileSync(path.join(ARTIFACTS, name), png);
  return PNG.sync.read(png);
}

// The stage's clear colour (cloud_scene.js SCENE_COLOURS.background, #0b0f14).
const BACKGROUND = [0x0b, 0x0f, 0x14];
const isBackground = (data, i) =>
  Math.abs(data[i] - BACKGROUND[0]) + Math.abs(data[i + 1] - BACKGROUND[1]) + Math.abs(data[i + 2] - BACKGROUND[2]) < 12;

/**
 * Share of pixels where one image shows something and the other the background: the shape of
 * what is drawn, which a new view changes and a new cloud of the same scene hardly does (its
 * colours do change: the distance is from the moving tool).
 */
function differingShare(a, b) {
  // Sampled on a grid of relative positions: the dock may give the canvas a few pixels more or
  // less between two screenshots (the alert strip above it grows and shrinks).
  const columns = 160, rows = 60;
  const sample = (image, gx, gy) => {
    const x = Math.min(image.width - 1, Math.floor((gx + 0.5) * image.width / columns));
    const y = Math.min(image.height - 1, Math.floor((gy + 0.5) * image.height / rows));
    return isBackground(image.data, 4 * (y * image.width + x));
  };
  let differ = 0;
  for (let gy = 0; gy < rows; gy++)
    for (let gx = 0; gx < columns; gx++)
      if (sample(a, gx, gy) !== sample(b, gx, gy)) differ++;
  return differ / (columns * rows);
}

/** CPU seconds per second of the page's renderer and worker threads (CDP TaskDuration). */
async function pageCpuPerSecond(durationMs) {
  const cdp = await page.context().newCDPSession(page);
  await cdp.send('Performance.enable');
  const read = async () => {
    const {metrics} = await cdp.send('Performance.getMetrics');
    return Object.fromEntries(metrics.map((m) => [m.name, m.value]));
  };
  const before = await read();
  const wallStart = performance.now();
  await page.waitForTimeout(durationMs);
  const afterMetrics = await read();
  const wallS = (performance.now() - wallStart) / 1000;
  await cdp.detach();
  return (afterMetrics.TaskDuration - before.TaskDuration) / wallS;
}

let browserRootPid = null;

// Chromium rewrites its process title: the arguments may be one space-separated string.
const commandLine = (pid) => readFileSync(`/proc/${pid}/cmdline`, 'utf8').split(/[\0 ]/);

/** The Chromium process started with this profile (its children are renderers, GPU, utility). */
function findBrowserPid(userDataDir) {
  for (const entry of readdirSync('/proc')) {
    if (!/^\d+$/.test(entry)) continue;
    try {
      const cmdline = commandLine(entry);
      if (cmdline.includes(`--user-data-dir=${userDataDir}`) && !cmdline.some((a) => a.startsWith('--type=')))
        return Number(entry);
    } catch {
      // gone meanwhile
    }
  }
  return null;
}

/** CPU seconds (user + system) so far of each kind of Chromium process under `rootPid`. */
function chromiumCpuSeconds(rootPid) {
  const parents = new Map(), seconds = new Map(), kinds = new Map();
  for (const entry of readdirSync('/proc')) {
    if (!/^\d+$/.test(entry)) continue;
    try {
      const stat = readFileSync(`/proc/${entry}/stat`, 'utf8');
      const fields = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
      parents.set(Number(entry), Number(fields[1]));
      seconds.set(Number(entry), (Number(fields[11]) + Number(fields[12])) / 100);  // clock ticks
      const type = commandLine(entry).find((a) => a.startsWith('--type='));
      kinds.set(Number(entry), type ? type.slice(7) : 'browser');
    } catch {
      // gone meanwhile
    }
  }
  const totals = {};
  for (const pid of seconds.keys()) {
    let p = pid;
    while (p && p !== rootPid) p = parents.get(p);
    if (p !== rootPid) continue;
    totals[kinds.get(pid)] = (totals[kinds.get(pid)] ?? 0) + seconds.get(pid);
  }
  return totals;
}

/** Clouds drawn per second and cloud bytes per second over `durationMs`. */
async function measureRates(durationMs) {
  const drawnBefore = await cloudsDrawn();
  const bytesBefore = [...received.values()].reduce((sum, m) => sum + m.bytes, 0);
  const processBefore = browserRootPid ? chromiumCpuSeconds(browserRootPid) : {};
  const start = performance.now();
  const cpu = await pageCpuPerSecond(durationMs);
  const seconds = (performance.now() - start) / 1000;
  const processAfter = browserRootPid ? chromiumCpuSeconds(browserRootPid) : {};
  const drawn = (await cloudsDrawn()) - drawnBefore;
  const bytes = [...received.values()].reduce((sum, m) => sum + m.bytes, 0) - bytesBefore;
  const processCpu = Object.fromEntries(Object.keys(processAfter).map(
      (kind) => [kind, Number((((processAfter[kind] ?? 0) - (processBefore[kind] ?? 0)) / seconds).toFixed(3))]));
  const {decodeMs} = await page.locator('[data-window="cloud"] .cloud-stats').evaluate(
      (node) => ({decodeMs: Number(node.textContent.match(/decoded in (\d+) ms/)?.[1])}));
  return {clouds_drawn_per_s: Number((drawn / seconds).toFixed(2)), cloud_bytes_per_s: Math.round(bytes / seconds),
          main_thread_task_s_per_s: Number(cpu.toFixed(3)), chromium_cpu_s_per_s_by_process: processCpu,
          last_decode_ms: decodeMs, load_average: readFileSync('/proc/loadavg', 'utf8').split(' ').slice(0, 3).join(' ')};
}

before(async () => {
  server = await startServer({env: {ROVDEPTH_PILOT_TOKEN: undefined, ROVDEPTH_OBSERVER_TOKEN: undefined}});
  ({page} = browser = await openBrowser());
  watchCloudSocket(page);
  // A fresh profile keeps no thin link; say so anyway, the test starts on the full cloud.
  // Every pixel, although WebGL runs on SwiftShader here (the window's auto choice would be thin).
  await page.goto(`${server.url}?layout=control&thin=0&cloud=full`);
});

after(async () => {
  await browser?.close();
  await server?.stop();
  if (Object.keys(FIGURES).length > 0) {
    mkdirSync(ARTIFACTS, {recursive: true});
    writeFileSync(path.join(ARTIFACTS, 'dashboard_cloud_figures.json'), JSON.stringify(FIGURES, null, 2));
    console.log(`figures: ${JSON.stringify(FIGURES)}`);
  }
});

test('the canvas shows the cloud and draws every point decoded', async () => {
  await page.waitForSelector(CANVAS, {timeout: 30000});
  await waitForClouds(1, 90000);
  const data = await dataset();
  const decoded = Number(data.pointsDecoded);
  assert.ok(decoded > 100000, `a full cloud of the dive has about a million points, the view decoded ${decoded}`);
  assert.equal(Number(data.pointsDrawn), decoded, 'the draw range is the decoded count');
  const message = received.get(Number(data.sequence));
  assert.ok(message, `the cloud of frame ${data.sequence} was received on the socket`);
  assert.equal(decoded, message.count, 'the count decoded is the count the server sent for that frame');
  assert.equal(message.decimation, 1, 'full mode');

  const image = await canvasPixels('dashboard_cloud_camera.png');
  await page.screenshot({path: path.join(ARTIFACTS, 'dashboard_cloud_page.png')});
  const colours = new Set();
  let lit = 0;
  for (let i = 0; i < image.data.length; i += 4) {
    const [r, g, b] = [image.data[i], image.data[i + 1], image.data[i + 2]];
    colours.add((r >> 3) << 10 | (g >> 3) << 5 | (b >> 3));
    if (r + g + b > 120) lit++;
  }
  assert.ok(colours.size > 50, `the canvas shows ${colours.size} colours: no cloud drawn`);
  assert.ok(lit / (image.width * image.height) > 0.1, `only ${(100 * lit / (image.width * image.height)).toFixed(1)} % of the canvas lit`);
  const stats = await page.locator('[data-window="cloud"] .cloud-stats').innerText();
  assert.match(stats, /points/);
});

test('the arm comes from telemetry (or the cloud header, said so); the line is the distance', async () => {
  // Read in one go, inside the page, once the frame the legend names is still in the page's
  // history: on a loaded machine a drawn cloud can be seconds behind telemetry (CI measured 0.29
  // clouds drawn per second), and a later lookup could find its frame already dropped.
  const handle = await page.waitForFunction(() => {
    const legend = document.querySelector('[data-window="cloud"] .cloud-legend')?.textContent ?? '';
    const found = legend.match(/Nearest surface point: (\d+) mm \(frame (\d+)\)/);
    if (!found) return null;
    const frame = window.rovdepth.ctx.frameBySequence(Number(found[2]));
    if (!frame) return null;
    return {legend, lengthMm: Number(found[1]), frame,
            note: document.querySelector('[data-window="cloud"] .cloud-note').textContent};
  }, null, {timeout: 60000, polling: 100});
  const shown = await handle.jsonValue();
  assert.ok(shown.frame, 'the frame the view names is one the page received');
  if (shown.frame.arm?.frames?.length >= 2 && shown.frame.camera) {
    assert.match(shown.legend, /Arm links and joints/);
    assert.doesNotMatch(shown.note, /cloud header/);
  } else {
    assert.match(shown.legend, /Arm links: not sent by this server/);
    assert.match(shown.note, /tool tip and camera drawn from the cloud header/);
  }
  // The line runs from the tool tip to the nearest point, both in the base frame: its length is
  // the server's distance of that frame (|tool_from_camera · p_C|) when the frames agree.
  assert.ok(Math.abs(shown.lengthMm - shown.frame.nearest_surface.distance_mm) <= 1,
            `line ${shown.lengthMm} mm, the server's nearest surface ${shown.frame.nearest_surface.distance_mm} mm`);
});

test('the preset views change the picture far more than a new cloud does', async () => {
  await page.getByRole('button', {name: 'Camera view of the cloud'}).click();
  await waitForClouds(1);
  const camera = await canvasPixels('dashboard_cloud_camera_a.png');
  await waitForClouds(1);
  const cameraAgain = await canvasPixels('dashboard_cloud_camera_b.png');
  const noise = differingShare(camera, cameraAgain);
  for (const name of ['side', 'top']) {
    await page.getByRole('button', {name: `${name === 'side' ? 'Side' : 'Top'} view of the cloud`}).click();
    await page.waitForFunction(([selector, view]) => document.querySelector(selector)?.dataset.view === view,
                               [CANVAS, name]);
    await waitForClouds(1);
    const view = await canvasPixels(`dashboard_cloud_${name}.png`);
    const change = differingShare(camera, view);
    assert.ok(change > Math.max(0.1, 3 * noise),
              `the ${name} view changes ${(100 * change).toFixed(1)} % of the pixels, a new cloud ${(100 * noise).toFixed(1)} %`);
  }
  await page.getByRole('button', {name: 'Camera view of the cloud'}).click();
});

test('colouring by image colour changes the colours of the same view', async () => {
  await waitForClouds(1);
  const byDistance = await canvasPixels('dashboard_cloud_distance_colours.png');
  await page.getByLabel('Colour by').selectOption('image');
  await waitForClouds(1);
  const byImage = await canvasPixels('dashboard_cloud_image_colours.png');
  // The dive's image is dim blue-green water; the distance map is saturated rainbow.
  const saturation = (image) => {
    let sum = 0, n = 0;
    for (let i = 0; i < image.data.length; i += 4) {
      const [r, g, b] = [image.data[i], image.data[i + 1], image.data[i + 2]];
      const max = Math.max(r, g, b);
      if (max < 40) continue;
      sum += (max - Math.min(r, g, b)) / max;
      n++;
    }
    return sum / Math.max(1, n);
  };
  assert.ok(saturation(byImage) < saturation(byDistance) - 0.2,
            `image colours ${saturation(byImage).toFixed(2)} vs distance ${saturation(byDistance).toFixed(2)} saturation`);
  await page.getByLabel('Colour by').selectOption('distance');
});

/** How long the page's own thread would be blocked decoding `message` (shared/cloud.mjs). */
async function mainThreadDecodeMs(message) {
  return page.evaluate(async (base64) => {
    const bytes = Uint8Array.from(atob(base64), (c) => c.charCodeAt(0));
    const {decodeCloud} = await import('/shared/cloud.mjs');
    const times = [];
    for (let i = 0; i < 3; i++) {
      const started = performance.now();
      await decodeCloud(bytes.slice());
      times.push(performance.now() - started);
    }
    return Math.min(...times);
  }, Buffer.from(message).toString('base64'));
}

test('figures: full cloud rates and the page CPU', async () => {
  await waitForClouds(1);
  FIGURES.full = await measureRates(15000);
  assert.ok(FIGURES.full.clouds_drawn_per_s > 0, 'full clouds are drawn');
  // Decoding in the worker pays if the page's thread would otherwise stall this long per cloud.
  FIGURES.full.main_thread_decode_ms = Math.round(await mainThreadDecodeMs(lastMessage));
});

test('the thin link switches the socket to thin: fewer points, all drawn', async () => {
  const fullCount = Number((await dataset()).pointsDecoded);
  await page.locator('#thin-link').check();
  await page.waitForFunction(() => document.body.dataset.thin === 'true');
  await page.waitForFunction(
      ([selector, limit]) => {
        const data = document.querySelector(selector)?.dataset;
        return data && Number(data.pointsDecoded) > 0 && Number(data.pointsDecoded) < limit;
      }, [CANVAS, fullCount / 4], {timeout: 30000});
  assert.ok(sent.some((text) => JSON.parse(text).mode === 'thin'), `the page asked for thin: sent ${JSON.stringify(sent)}`);
  const data = await dataset();
  assert.equal(Number(data.pointsDrawn), Number(data.pointsDecoded));
  const message = received.get(Number(data.sequence));
  assert.equal(message.decimation, 4, 'thin mode sends every 4th pixel');
  assert.equal(Number(data.pointsDecoded), message.count);
  await waitForClouds(1);
  // Drawn on demand: while nothing moves, a render per cloud (and one more when its frame's
  // telemetry comes after it), no loop in between.
  const rendersBefore = Number((await dataset()).renders), cloudsBefore = await cloudsDrawn();
  FIGURES.thin = await measureRates(10000);
  const renders = Number((await dataset()).renders) - rendersBefore, clouds = (await cloudsDrawn()) - cloudsBefore;
  assert.ok(renders <= 2 * clouds + 1, `${renders} renders for ${clouds} clouds in 10 s`);
  FIGURES.thin.renders_per_s = Number((renders / 10).toFixed(2));
  FIGURES.thin.main_thread_decode_ms = Math.round(await mainThreadDecodeMs(lastMessage));
  assert.ok(FIGURES.thin.cloud_bytes_per_s < FIGURES.full.cloud_bytes_per_s,
            `thin ${FIGURES.thin.cloud_bytes_per_s} B/s, full ${FIGURES.full.cloud_bytes_per_s} B/s`);
  await page.locator('#thin-link').uncheck();
  await page.waitForFunction(
      ([selector, limit]) => Number(document.querySelector(selector)?.dataset.pointsDecoded) > limit,
      [CANVAS, fullCount / 2], {timeout: 30000});
  assert.equal(JSON.parse(sent.at(-1)).mode, 'full');
});

test('closing the window closes its socket; reopened, it draws again', async () => {
  const open = () => cloudSockets.filter((socket) => !socket.isClosed());
  assert.equal(open().length, 1, 'one cloud socket while the window is open');
  const before = cloudSockets.length;
  const oldCanvas = await page.locator(CANVAS).elementHandle();
  await page.evaluate(() => window.rovdepth.dock.close('cloud'));
  await page.waitForFunction(() => !document.querySelector('[data-window="cloud"] canvas'));
  const deadline = Date.now() + 10000;
  while (open().length > 0 && Date.now() < deadline) await page.waitForTimeout(100);
  assert.equal(open().length, 0, 'the closed window closed its socket');
  await page.evaluate(() => window.rovdepth.dock.open('cloud'));
  await page.waitForSelector(CANVAS, {timeout: 30000});
  await page.waitForFunction((selector) => Number(document.querySelector(selector)?.dataset.cloudsDrawn) >= 1,
                             CANVAS, {timeout: 60000});
  assert.equal(cloudSockets.length, before + 1, 'the reopened window opened one socket');
  assert.equal(await oldCanvas.evaluate((canvas) => canvas.isConnected), false, 'the old canvas is gone');
  assert.equal(await page.locator(CANVAS).count(), 1, 'one canvas in the reopened window');
});

test('a server whose reads need a role: the view says sign in is needed', async () => {
  const source = path.join(REPO, 'config', 'synthetic-dive.json');
  const config = JSON.parse(readFileSync(source, 'utf8'));
  config.arm = path.resolve(path.dirname(source), config.arm);
  config.access = {open_reads: 'never'};
  const configDir = mkdtempSync(path.join(tmpdir(), 'rovdepth-browser-config-'));
  const file = path.join(configDir, 'closed-reads.json');
  writeFileSync(file, JSON.stringify(config, null, 2));
  // One server at a time on this machine: the open one is done with.
  await browser.close();
  browser = null;
  await server.stop();
  server = await startServer({args: ['--config', file], env: {ROVDEPTH_PILOT_TOKEN: 'p'.repeat(32), ROVDEPTH_OBSERVER_TOKEN: 'o'.repeat(32)}});
  try {
    ({page} = browser = await openBrowser());
    await page.goto(`${server.url}?layout=control`);
    const root = page.locator('[data-window="cloud"]');
    await page.waitForFunction(() => document.querySelector('[data-window="cloud"]')?.dataset.cloudState === 'signin',
                               null, {timeout: 30000});
    assert.match(await root.locator('.cloud-message').innerText(), /Sign in needed/);
    assert.equal(Number((await dataset()).cloudsDrawn ?? 0), 0);
  } finally {
    rmSync(configDir, {recursive: true, force: true});
  }
});
