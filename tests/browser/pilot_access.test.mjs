// The pilot page against a server whose reads need a role (issue 8 §4), in headless Chromium:
// the sign-in panel and the SIGN IN banner instead of a blank page, a wrong token refused with
// the server's words, the right one bringing the live video and the distance, sign-out back to
// the panel; and the legend following a colour map changed live by a script.
import assert from 'node:assert/strict';
import {mkdtempSync, readFileSync, rmSync, writeFileSync} from 'node:fs';
import {tmpdir} from 'node:os';
import path from 'node:path';
import test, {after, before} from 'node:test';

import {fileStops, legendStops, openBrowser, REPO, screenshot, startServer} from './harness.mjs';

const colormapFile =
    JSON.parse(readFileSync(new URL('../../shared/colormap.json', import.meta.url), 'utf8'));
// Tokens of the bearer token68 alphabet, 16+ characters, different from each other.
const PILOT_TOKEN = 'pilot-browser-test-0123456789abcdef';
const OBSERVER_TOKEN = 'observer-browser-test-0123456789abcdef';

let server;
let browser;
let page;
let configDir;

/** The synthetic dive with closed reads, written to a temp folder (its arm path made absolute). */
function writeClosedConfig() {
  const source = path.join(REPO, 'config', 'synthetic-dive.json');
  const config = JSON.parse(readFileSync(source, 'utf8'));
  // "arm" names a file relative to the config's own folder, which the copy does not share.
  config.arm = path.resolve(path.dirname(source), config.arm);
  config.access = {open_reads: 'never'};
  configDir = mkdtempSync(path.join(tmpdir(), 'rovdepth-browser-config-'));
  const file = path.join(configDir, 'closed-reads.json');
  writeFileSync(file, JSON.stringify(config, null, 2));
  return file;
}

const text = async (selector) => (await page.locator(selector).innerText()).trim();
const FPS = '[data-window="status"] [data-figure="fps"] dd:not(.status-detail)';

/** Whether any value the page keeps in this browser's storage holds the text. */
const storageHolds = (needle) => page.evaluate((n) => [localStorage, sessionStorage].some(
    (s) => Object.keys(s).some((k) => k.includes(n) || String(s.getItem(k)).includes(n))), needle);

async function fetchStatus(token = PILOT_TOKEN) {
  const response = await fetch(
      new URL('api/v1/status', server.url), {headers: {Authorization: `Bearer ${token}`}});
  assert.equal(response.status, 200);
  return response.json();
}

before(async () => {
  server = await startServer({
    args: ['--config', writeClosedConfig()],
    env: {ROVDEPTH_PILOT_TOKEN: PILOT_TOKEN, ROVDEPTH_OBSERVER_TOKEN: OBSERVER_TOKEN},
  });
  browser = await openBrowser();
  page = browser.page;
  page.setDefaultTimeout(60000);  // two shared cores: a busy renderer answers late
});

after(async () => {
  await browser?.close();
  const ended = await server?.stop();
  if (configDir) rmSync(configDir, {recursive: true, force: true});
  // The log names where the tokens came from, never a token.
  const log = server?.stderr.join('\n') ?? '';
  assert.ok(!log.includes(PILOT_TOKEN) && !log.includes(OBSERVER_TOKEN), 'a token is in the log');
  assert.deepEqual(ended, {code: 0, signal: null}, log);
});

test('closed reads: the page asks for a token and says SIGN IN, not CONNECTION LOST', async () => {
  // The server really refuses an anonymous read (so the page is not just guessing).
  const anonymous = await fetch(new URL('api/v1/status', server.url));
  assert.equal(anonymous.status, 401);

  await page.goto(server.url);
  await page.locator('#signin').waitFor({state: 'visible', timeout: 10000});
  // The figures of the status window must not outlive a sign-out either: open it.
  await page.evaluate(() => window.rovdepth.dock.open('status'));
  await page.locator(FPS).waitFor({timeout: 10000});
  assert.equal(await text(FPS), '—');
  await page.waitForFunction(
      () => document.getElementById('alert-title').textContent === 'SIGN IN', null,
      {timeout: 5000});
  assert.match(await text('#alert-detail'), /^to see the distances/);
  assert.equal(await text('#distance-state'), 'SIGN IN to see the distances');
  assert.equal((await page.locator('#distance').textContent()).trim(), '—');
  assert.equal(await text('#video-state-title'), 'SIGN IN');
  assert.equal(await text('#link-text'), 'SIGN IN');  // upper case by the stylesheet
  assert.equal(await page.evaluate(() => document.body.classList.contains('untrusted')), true);
  // The panel says what the token is and where the operator finds it.
  const help = await text('#signin-help');
  assert.match(help, /~\/\.local\/state\/rovdepth\/<config name>\/pilot\.token/);
  assert.match(help, /observer\.token/);
  assert.match(help, /server's log/);
  assert.equal(
      await page.evaluate(() => document.activeElement?.id), 'signin-token',
      'the token field has the focus');
  // The stream is not retried against a server that refuses it.
  assert.equal(await page.locator('#video').getAttribute('data-stream'), 'signin');
  await screenshot(page, 'pilot_signin.png');
  await page.setViewportSize({width: 390, height: 844});
  try {
    await page.waitForTimeout(300);
    const box = await page.locator('.signin-card').boundingBox();
    assert.ok(box.x >= 0 && box.x + box.width <= 390, 'the panel fits a phone\'s width');
    await screenshot(page, 'pilot_signin_narrow.png', {fullPage: true});
  } finally {
    await page.setViewportSize({width: 1600, height: 900});
  }
});

test('a wrong token is refused with the server\'s message and the panel stays', async () => {
  // The page also asks GET api/v1/session who it is: the sign-in is the POST.
  const posted = page.waitForRequest(
      (r) => r.url().endsWith('/api/v1/session') && r.method() === 'POST');
  await page.fill('#signin-token', 'not-the-token-0123456789');
  await page.click('#signin-submit');
  const request = await posted;
  assert.equal(request.method(), 'POST');
  assert.equal(request.headers()['content-type'], 'application/json');
  assert.deepEqual(JSON.parse(request.postData()), {token: 'not-the-token-0123456789'});
  await page.waitForFunction(
      () => /^Refused: /.test(document.getElementById('signin-notice').textContent), null,
      {timeout: 5000});
  assert.equal(
      await text('#signin-notice'),
      'Refused: the token is neither the pilot\'s nor the observer\'s.');
  assert.equal(await page.locator('#signin').isVisible(), true);
  assert.equal(await text('#alert-title'), 'SIGN IN');
  // Nothing of the token reaches the address bar or the page's storage (which keeps layouts).
  assert.equal(new URL(page.url()).searchParams.get('layout'), 'control');
  assert.deepEqual([...new URL(page.url()).searchParams.keys()], ['layout']);
  assert.equal(await storageHolds('not-the-token'), false);
});

test('the right token shows the live video and the distance; the role is named', async () => {
  await page.fill('#signin-token', `${OBSERVER_TOKEN}\n`);  // as copied from a token file
  await page.click('#signin-submit');
  await page.locator('#signin').waitFor({state: 'hidden', timeout: 5000});
  await page.waitForFunction(() => {
    const canvas = document.getElementById('stream');
    // Full size on a full link: the overlay stream is not scaled.
    return Number(canvas.dataset.framesDrawn) > 0 && canvas.dataset.imageSize === '1280x960';
  }, null, {timeout: 30000});
  await page.waitForFunction(
      () => /^\d+$/.test(document.getElementById('distance-number').textContent), null,
      {timeout: 10000});
  // Connected: neither asking for a token nor without status. Waited for, not read once: one
  // status answer later than the page's 1 s limit (a busy machine) rightly shows CONNECTION LOST
  // until the next answer.
  await page.waitForFunction(
      () => !['SIGN IN', 'CONNECTION LOST', 'CONNECTING'].includes(
          document.getElementById('alert-title').textContent),
      null, {timeout: 10000});
  assert.equal(await text('#access-text'), 'signed in · observer');
  assert.equal(await text('#access-action'), 'Sign out');
  assert.equal(await page.locator('#signin-token').inputValue(), '', 'the field is cleared');
  const cookies = await browser.context.cookies(server.url);
  const session = cookies.find((c) => c.name === 'rovdepth_session');
  assert.ok(session, 'the session cookie is set');
  assert.equal(session.httpOnly, true);
  assert.equal(session.sameSite, 'Strict');
  assert.equal(
      await page.evaluate(() => document.cookie), '', 'the page cannot read the session cookie');
  assert.equal(await storageHolds(OBSERVER_TOKEN), false);
  assert.equal(await page.evaluate(() => window.rovdepth.ctx.session.canWrite), false);
});

test('the legend follows a colour map changed live by a script with the pilot token', async () => {
  assert.equal((await fetchStatus()).overlay.colormap, 'rainbow');
  assert.deepEqual((await legendStops(page)).stops, fileStops(colormapFile, 'rainbow'));
  const answer = await fetch(new URL('api/v1/params', server.url), {
    method: 'PATCH',
    headers: {
      'Authorization': `Bearer ${PILOT_TOKEN}`,
      'Content-Type': 'application/merge-patch+json',
    },
    body: JSON.stringify({overlay: {colormap: 'colour-blind-safe'}}),
  });
  assert.equal(answer.status, 200, await answer.text());
  const changedAt = Date.now();
  const wanted = fileStops(colormapFile, 'colour-blind-safe');
  await page.waitForFunction((stops) => {
    const gradient = getComputedStyle(document.querySelector('.legend-bar')).backgroundImage;
    return stops.every(
        ({position, rgb}) => gradient.includes(`rgb(${rgb.join(', ')}) ${position * 100}%`));
  }, wanted, {timeout: 20000});  // within a poll; generous for two shared cores
  console.log(`legend showed colour-blind-safe ${Date.now() - changedAt} ms after the PATCH`);
  const {gradient, stops} = await legendStops(page);
  assert.deepEqual(stops, wanted, gradient);
  assert.equal(await text('.legend-map'), 'colour-blind-safe');
  assert.match(
      await page.locator('#legend').getAttribute('aria-label'),
      /^Distance colour scale, colour-blind-safe: bright yellow at 100 mm or nearer, dark blue/);
  assert.equal((await fetchStatus()).overlay.colormap, 'colour-blind-safe');
  // For the picture: a live moment, the overlay in the new colours (not greyed as not current).
  // A loaded machine may not give one within the time; the legend above is what is checked.
  await page
      .waitForFunction(() => !document.body.classList.contains('untrusted'), null, {timeout: 10000})
      .catch(() => console.log('no trusted moment for the screenshot within 10 s'));
  await screenshot(page, 'pilot_colour_blind_safe.png');
});

test('signing out ends the session and brings the panel back', async () => {
  const ended = page.waitForResponse(
      (r) => r.url().endsWith('/api/v1/session') && r.request().method() === 'DELETE');
  await page.click('#access-action');
  assert.equal((await ended).status(), 204);
  await page.locator('#signin').waitFor({state: 'visible', timeout: 5000});
  await page.waitForFunction(
      () => document.getElementById('alert-title').textContent === 'SIGN IN', null,
      {timeout: 5000});
  assert.equal(await text('#distance-state'), 'SIGN IN to see the distances');
  assert.equal((await page.locator('#distance').textContent()).trim(), '—');
  assert.equal(await text(FPS), '—', 'no figure of the signed-in time is left on screen');
  await page.waitForFunction(
      () => document.getElementById('video').dataset.stream === 'signin', null, {timeout: 5000});
  assert.equal(await text('#access-text'), 'not signed in');
  const cookies = await browser.context.cookies(server.url);
  assert.equal(cookies.find((c) => c.name === 'rovdepth_session'), undefined);
});

test('past 5 wrong tokens the panel shows the wait the server asks for', async () => {
  for (let i = 0; i < 6; i++) {
    await page.fill('#signin-token', `wrong-token-${i}-0123456789abcdef`);
    const answered = page.waitForResponse(
        (r) => r.url().endsWith('/api/v1/session') && r.request().method() === 'POST');
    await page.click('#signin-submit');
    const response = await answered;
    if (response.status() === 429) break;
    assert.equal(response.status(), 401);
    // The page selects the field's text once it has handled a refusal: ready for the next try.
    await page.waitForFunction(() => {
      const field = document.getElementById('signin-token');
      return field.value !== '' && field.selectionStart === 0 &&
          field.selectionEnd === field.value.length;
    }, null, {timeout: 5000});
  }
  await page.waitForFunction(
      () => /Wait \d+ s before the next try\.$/.test(
          document.getElementById('signin-notice').textContent),
      null, {timeout: 5000});
  assert.match(await text('#signin-notice'), /failed logins from this address/i);
  assert.equal(await page.locator('#signin-submit').isDisabled(), true);
});
