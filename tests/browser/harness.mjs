// What the browser tests share: the real server on a free loopback port with its own state
// folder and this tree's web/, headless Chromium with a fresh profile, and screenshots.
// Env: ROVDEPTH_BIN (the server binary), ARTIFACT_DIR (screenshots; default beside the binary),
// CHROMIUM_BIN (default /usr/bin/chromium).
import assert from 'node:assert/strict';
import {spawn} from 'node:child_process';
import {mkdirSync, mkdtempSync, rmSync, statSync} from 'node:fs';
import {tmpdir} from 'node:os';
import path from 'node:path';
import {createInterface} from 'node:readline';
import {fileURLToPath} from 'node:url';

let chromium;
try {
  ({chromium} = await import('playwright-core'));
} catch (error) {
  throw new Error(`playwright-core is not installed: run "cd tests && npm ci" (${error.message})`);
}

const CHROMIUM = process.env.CHROMIUM_BIN || '/usr/bin/chromium';
const CHROMIUM_ARGS = [
  '--headless=new', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync'
];
export const BIN = process.env.ROVDEPTH_BIN;
assert.ok(BIN, 'ROVDEPTH_BIN must name the rovdepth binary');
export const ARTIFACTS =
    process.env.ARTIFACT_DIR || path.join(path.dirname(path.resolve(BIN)), 'artifacts', 'browser');
export const REPO = fileURLToPath(new URL('../../', import.meta.url));
// The page of this tree, whichever tree the binary was built from.
const WEB_ROOT = path.join(REPO, 'web');

/**
 * Starts the server on a free loopback port with a fresh state folder (no parameter changes,
 * presets or tokens left by other runs) and resolves once it printed its URL.
 * @param {object} [o]
 * @param {string[]} [o.args]  more command-line arguments (e.g. --config FILE)
 * @param {object} [o.env]  environment variables added to (undefined: removed from) this one's
 * @returns {Promise<{process, url, exited: Promise<{code, signal}>, stderr: string[], stop}>}
 */
export function startServer({args = [], env = {}} = {}) {
  const stateDir = mkdtempSync(path.join(tmpdir(), 'rovdepth-browser-state-'));
  const childEnv = {...process.env};
  for (const [name, value] of Object.entries(env)) {
    if (value === undefined)
      delete childEnv[name];
    else
      childEnv[name] = value;
  }
  const child = spawn(
      BIN,
      [
        '--port', '0', '--bind', '127.0.0.1', '--state-dir', stateDir, '--web-root', WEB_ROOT,
        ...args
      ],
      {stdio: ['ignore', 'pipe', 'pipe'], env: childEnv});
  const stderr = [];
  createInterface({input: child.stderr}).on('line', (line) => stderr.push(line));
  const exited =
      new Promise((resolve) => child.on('exit', (code, signal) => resolve({code, signal})));
  exited.then(() => rmSync(stateDir, {recursive: true, force: true}));
  /** SIGTERM unless it already ended; resolves with how it ended. */
  const stop = async () => {
    if (child.exitCode === null && child.signalCode === null) child.kill('SIGTERM');
    return exited;
  };
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => {
      stop();
      reject(new Error(`server printed no URL within 60 s; stderr:\n${stderr.join('\n')}`));
    }, 60000);
    createInterface({input: child.stdout}).on('line', (line) => {
      const match = line.match(/http:\/\/127\.0\.0\.1:\d+\//);
      if (match) {
        clearTimeout(timer);
        resolve({process: child, url: match[0], exited, stderr, stop});
      }
    });
    child.on('error', (error) => {
      clearTimeout(timer);
      reject(error);
    });
    exited.then(({code, signal}) => {
      clearTimeout(timer);
      reject(new Error(`server exited (code ${code}, signal ${
          signal}) before printing its URL; stderr:\n${stderr.join('\n')}`));
    });
  });
}

/**
 * Headless Chromium with a fresh profile: {context, page, close}. Page errors are printed.
 */
export async function openBrowser() {
  const userDataDir = mkdtempSync(path.join(tmpdir(), 'rovdepth-chromium-'));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM,
    args: CHROMIUM_ARGS,
    viewport: {width: 1600, height: 900},
  });
  const page = context.pages()[0] ?? (await context.newPage());
  page.on('pageerror', (error) => console.log(`page error: ${error.message}`));
  const close = async () => {
    await context.close();
    rmSync(userDataDir, {recursive: true, force: true});
  };
  return {context, page, close};
}

/**
 * A fresh browser on `url` with the control layout, signed in with `token` through the page's
 * own sign-in: what openBrowser returns.
 */
export async function openSignedInBrowser(url, token) {
  const opened = await openBrowser();
  const {page} = opened;
  await page.goto(`${url}?layout=control`);
  await page.waitForFunction(() => window.rovdepth?.ctx, null, {timeout: 15000});
  const outcome = await page.evaluate((t) => window.rovdepth.ctx.signIn(t), token);
  if (!outcome.ok) {
    await opened.close();
    throw new Error(`sign-in refused: ${JSON.stringify(outcome)}`);
  }
  return opened;
}

/** Saves a screenshot of the page into ARTIFACTS and returns its path. */
export async function screenshot(page, name, options = {}) {
  mkdirSync(ARTIFACTS, {recursive: true});
  const file = path.join(ARTIFACTS, name);
  await page.screenshot({path: file, ...options});
  assert.ok(statSync(file).size > 10000, `${file} is suspiciously small`);
  return file;
}

/** The legend bar's gradient as [{position, rgb}], read from the computed style. */
export async function legendStops(page) {
  const gradient =
      await page.locator('.legend-bar').evaluate((bar) => getComputedStyle(bar).backgroundImage);
  return {
    gradient,
    stops: [...gradient.matchAll(/rgb\((\d+), (\d+), (\d+)\) ([\d.]+)%/g)].map(
        (m) => ({position: Number(m[4]) / 100, rgb: [Number(m[1]), Number(m[2]), Number(m[3])]})),
  };
}

/** The stops of the map `name` in shared/colormap.json, as legendStops() reads them. */
export function fileStops(colormapFile, name) {
  return colormapFile.maps[name].stops.map(({position, rgb}) => ({position, rgb}));
}
