// The dashboard's frame in headless Chromium against the real server: each named layout shows
// its windows (a screenshot of each), keys switch them, a window closed and one opened survive a
// reload, Reset layout brings the default back, the thin-link switch asks the telemetry for less,
// an observer is told why nothing can be changed, a layout saved on the server by the pilot
// comes back in a second browser, and the joints window's side view follows the arm.
import assert from 'node:assert/strict';
import test, {after, before} from 'node:test';

import {openBrowser, screenshot, startServer} from './harness.mjs';

// Tokens as pilot_access.test.mjs: from the environment when given, else fixed test ones.
const PILOT_TOKEN = process.env.ROVDEPTH_PILOT_TOKEN || 'pilot-layout-test-0123456789abcdef';
const OBSERVER_TOKEN =
    process.env.ROVDEPTH_OBSERVER_TOKEN || 'observer-layout-test-0123456789abcdef';
const LAYOUT_WINDOWS = {
  control: ['overlay', 'cloud', 'params'],
  approach: ['left', 'distance', 'cloud'],
  fine: ['overlay'],
};

let server;
let browser;

before(async () => {
  server = await startServer(
      {env: {ROVDEPTH_PILOT_TOKEN: PILOT_TOKEN, ROVDEPTH_OBSERVER_TOKEN: OBSERVER_TOKEN}});
  browser = await openBrowser();
});

after(async () => {
  await browser?.close();
  const ended = await server?.stop();
  assert.deepEqual(ended, {code: 0, signal: null}, server?.stderr.join('\n'));
});

/** The windows the dock shows, sorted. */
async function shownWindows(page) {
  return (await page.$$eval('.dv-dockview [data-window]', (els) => els.map((e) => e.dataset.window)))
      .sort();
}

async function waitForWindows(page, ids) {
  for (const id of ids)
    await page.locator(`[data-window="${id}"]`).waitFor({state: 'visible', timeout: 15000});
  const wanted = [...ids].sort();
  const deadline = Date.now() + 10000;
  let shown;
  while (JSON.stringify(shown = await shownWindows(page)) !== JSON.stringify(wanted)) {
    if (Date.now() > deadline)
      assert.fail(`the dock shows ${shown.join(', ')}; expected ${wanted.join(', ')}`);
    await page.waitForTimeout(100);
  }
}

/** Signs in through the page's own panel (open reads: the top bar's Sign in opens it). */
async function signIn(page, token) {
  await page.locator('#access-action').waitFor({state: 'visible', timeout: 10000});
  assert.equal(await page.locator('#access-action').innerText(), 'Sign in');
  await page.click('#access-action');
  await page.fill('#signin-token', token);
  await page.click('#signin-submit');
  await page.locator('#signin').waitFor({state: 'hidden', timeout: 5000});
}

async function signOut(context) {
  await context.request.delete(
      new URL('api/v1/session', server.url).href, {headers: {Origin: new URL(server.url).origin}});
}

test('each named layout shows its windows, and only those', async () => {
  const {page} = browser;
  for (const [name, ids] of Object.entries(LAYOUT_WINDOWS)) {
    await page.goto(new URL(`?layout=${name}`, server.url).href);
    await waitForWindows(page, ids);
    assert.deepEqual(await shownWindows(page), [...ids].sort(), name);
    assert.equal(await page.evaluate(() => document.body.dataset.layout), name);
    // The alert strip is outside the dock: seen in every layout.
    assert.equal(await page.locator('#alerts').isVisible(), true, `${name}: alert strip`);
    if (name === 'fine') {
      // No key press, no full screen: the overlay fills the page, no tabs, no top bar.
      assert.equal(await page.locator('#topbar').isVisible(), false);
      assert.equal(await page.locator('.dv-tabs-and-actions-container').first().isVisible(), false);
      const box = await page.locator('[data-window="overlay"]').boundingBox();
      const strip = await page.locator('#alerts').boundingBox();
      assert.ok(box.width >= 1590 && box.y <= strip.y + strip.height + 2, JSON.stringify(box));
      assert.ok(box.y + box.height >= 890, 'the overlay reaches the bottom of the page');
    } else {
      assert.equal(await page.locator('#topbar').isVisible(), true);
      assert.equal(
          await page.locator(`[data-layout-name="${name}"]`).getAttribute('aria-pressed'), 'true');
    }
    await page.waitForTimeout(500);  // a moment for the windows to draw what they have
    await screenshot(page, `layout-${name}.png`);
  }
});

test('keys 1/2/3 switch layouts and the address follows; ? lists every key', async () => {
  const {page} = browser;
  await page.goto(new URL('?layout=control', server.url).href);
  await waitForWindows(page, LAYOUT_WINDOWS.control);
  await page.locator('body').click({position: {x: 5, y: 5}});
  await page.keyboard.press('2');
  await waitForWindows(page, LAYOUT_WINDOWS.approach);
  assert.equal(new URL(page.url()).searchParams.get('layout'), 'approach');
  await page.keyboard.press('3');
  await waitForWindows(page, LAYOUT_WINDOWS.fine);
  assert.equal(await page.evaluate(() => document.body.dataset.layout), 'fine');
  await page.keyboard.press('1');
  await waitForWindows(page, LAYOUT_WINDOWS.control);
  await page.keyboard.press('?');
  await page.locator('#help').waitFor({state: 'visible', timeout: 5000});
  const listed = await page.$$eval('#help-keys kbd', (els) => els.map((e) => e.textContent));
  const registered =
      await page.evaluate(() => window.rovdepth.ctx.keys.list().map((k) => k.key));
  assert.deepEqual(listed, registered);
  for (const key of ['1', '2', '3', 'f', '?']) assert.ok(listed.includes(key), key);
  await page.keyboard.press('Escape');
  await page.locator('#help').waitFor({state: 'hidden', timeout: 5000});
});

test('a window closed, one opened and a divider moved survive a reload; Reset brings back the default', async () => {
  const {page} = browser;
  await page.goto(new URL('?layout=control', server.url).href);
  await waitForWindows(page, LAYOUT_WINDOWS.control);
  // Close params by the close button of its group's header.
  await page.click('button.window-close[data-closes="params"]');
  await waitForWindows(page, ['overlay', 'cloud']);
  // Open status and joints from the Windows menu; the menu shows what is open.
  await page.click('#windows-button');
  assert.equal(await page.locator('[data-window-toggle="params"]').getAttribute('aria-checked'), 'false');
  await page.click('[data-window-toggle="status"]');
  await page.click('[data-window-toggle="joints"]');
  assert.equal(await page.locator('[data-window-toggle="status"]').getAttribute('aria-checked'), 'true');
  await page.keyboard.press('Escape');
  await waitForWindows(page, ['overlay', 'cloud', 'status', 'joints']);
  // Move the divider right of the overlay 150 px to the right.
  const before = (await page.locator('[data-window="overlay"]').boundingBox()).width;
  const sash = await page.evaluate(() => {
    const overlay = document.querySelector('[data-window="overlay"]').getBoundingClientRect();
    const sashes = [...document.querySelectorAll('.dv-sash')].map((s) => s.getBoundingClientRect())
                       .filter((r) => r.height > 100 && Math.abs(r.left + r.width / 2 - overlay.right) < 8);
    return sashes.length ? {x: sashes[0].left + sashes[0].width / 2, y: sashes[0].top + sashes[0].height / 2} : null;
  });
  assert.ok(sash, 'a divider beside the overlay');
  await page.mouse.move(sash.x, sash.y);
  await page.mouse.down();
  await page.mouse.move(sash.x + 75, sash.y, {steps: 5});
  await page.mouse.move(sash.x + 150, sash.y, {steps: 5});
  await page.mouse.up();
  const moved = (await page.locator('[data-window="overlay"]').boundingBox()).width;
  assert.ok(Math.abs(moved - before - 150) < 20, `overlay ${before} → ${moved} px`);
  await page.waitForTimeout(600);  // the arrangement is kept 250 ms after the last change

  await page.reload();
  await waitForWindows(page, ['overlay', 'cloud', 'status', 'joints']);
  assert.deepEqual(await shownWindows(page), ['cloud', 'joints', 'overlay', 'status']);
  const restored = (await page.locator('[data-window="overlay"]').boundingBox()).width;
  assert.ok(Math.abs(restored - moved) < 4, `overlay width ${moved} kept as ${restored}`);
  // Another layout and back: each named layout is kept on its own.
  await page.keyboard.press('2');
  await waitForWindows(page, LAYOUT_WINDOWS.approach);
  await page.keyboard.press('1');
  await waitForWindows(page, ['overlay', 'cloud', 'status', 'joints']);
  // Without ?layout= the page shows the layout shown last.
  await page.goto(server.url);
  await waitForWindows(page, ['overlay', 'cloud', 'status', 'joints']);
  assert.equal(await page.evaluate(() => document.body.dataset.layout), 'control');

  await page.click('#layout-button');
  await page.click('#layout-reset');
  await waitForWindows(page, LAYOUT_WINDOWS.control);
  await page.reload();
  await waitForWindows(page, LAYOUT_WINDOWS.control);
  assert.deepEqual(await shownWindows(page), [...LAYOUT_WINDOWS.control].sort());
});

test('the thin-link switch asks the telemetry for a lower rate, is kept, and ?thin=1 starts thin', async () => {
  const {page} = browser;
  const sent = [];
  const watch = (ws) => {
    if (ws.url().endsWith('/ws/v1/telemetry')) ws.on('framesent', (f) => sent.push(f.payload));
  };
  page.on('websocket', watch);
  try {
    await page.goto(new URL('?layout=control', server.url).href);
    await page.waitForFunction(() => window.rovdepth.ctx.telemetryState === 'open', null, {timeout: 15000});
    await page.waitForFunction(() => window.rovdepth.ctx.frame !== null, null, {timeout: 30000});
    assert.equal(await page.locator('#thin-link').isChecked(), false);
    await page.click('#thin-link');
    await page.waitForFunction(() => window.rovdepth.ctx.link.thin === true);
    const deadline = Date.now() + 5000;
    while (!sent.some((p) => JSON.parse(p).rate_hz === 2) && Date.now() < deadline)
      await page.waitForTimeout(100);
    assert.ok(sent.some((p) => JSON.parse(p).rate_hz === 2), `sent: ${sent.join(' ')}`);
    // The bandwidth in the top bar is a number of kB/s.
    assert.match(await page.locator('#bandwidth').innerText(), /^\d+(\.\d)? (kB|MB)\/s$/);
    await page.reload();
    assert.equal(await page.locator('#thin-link').isChecked(), true);
    await page.click('#thin-link');
    await page.goto(new URL('?layout=control&thin=1', server.url).href);
    assert.equal(await page.locator('#thin-link').isChecked(), true);
    await page.click('#thin-link');  // leave the browser on a full link
  } finally {
    page.off('websocket', watch);
  }
});

test('an observer is told why nothing can be changed; saving a layout is refused with the reason', async () => {
  const {page, context} = browser;
  await page.goto(new URL('?layout=control', server.url).href);
  await signIn(page, OBSERVER_TOKEN);
  try {
    await page.waitForFunction(() => window.rovdepth.ctx.session.role === 'observer', null,
                               {timeout: 10000});
    assert.equal(await page.evaluate(() => window.rovdepth.ctx.session.canWrite), false);
    await page.locator('#read-only').waitFor({state: 'visible', timeout: 5000});
    assert.match(await page.locator('#read-only').innerText(), /^Observer: .*pilot/);
    assert.equal(await page.locator('#access-text').innerText(), 'signed in · observer');
    await page.click('#layout-button');
    assert.equal(await page.locator('#layout-save-submit').isDisabled(), true);
    assert.match(await page.locator('#layout-save-reason').innerText(), /^Saving needs the pilot: Observer/);
    await page.click('#layout-button');
  } finally {
    await signOut(context);
  }
});

test('a layout the pilot saves on the server comes back in a second browser with ?layout=', async (t) => {
  const probe = await fetch(new URL('api/v1/layouts', server.url),
                            {headers: {Authorization: `Bearer ${PILOT_TOKEN}`}});
  if (probe.status === 404) {
    t.skip('this server has no /api/v1/layouts (SERVER milestone s3)');
    return;
  }
  const {page, context} = browser;
  await page.goto(new URL('?layout=approach', server.url).href);
  await waitForWindows(page, LAYOUT_WINDOWS.approach);
  await signIn(page, PILOT_TOKEN);
  await page.waitForFunction(() => window.rovdepth.ctx.session.canWrite === true, null, {timeout: 10000});
  // Make it unlike any named layout: add the joints window.
  await page.click('#windows-button');
  await page.click('[data-window-toggle="joints"]');
  await page.keyboard.press('Escape');
  await waitForWindows(page, [...LAYOUT_WINDOWS.approach, 'joints']);
  await page.click('#layout-button');
  // A key typed into a field is the field's: the layout stays.
  await page.locator('#layout-save-name').focus();
  await page.keyboard.press('1');
  assert.equal(await page.evaluate(() => document.body.dataset.layout), 'approach');
  assert.equal(await page.locator('#layout-save-name').inputValue(), '1');
  await page.fill('#layout-save-name', 'dive-3-approach');
  const put = page.waitForResponse((r) => r.request().method() === 'PUT');
  await page.click('#layout-save-submit');
  const answer = await put;
  assert.ok([200, 201].includes(answer.status()), `PUT answered ${answer.status()}`);
  assert.equal(new URL(answer.url()).pathname, '/api/v1/layouts/dive-3-approach');
  await page.locator('[data-saved-layout="dive-3-approach"]').waitFor({timeout: 5000});
  const stored = await (await fetch(new URL('api/v1/layouts/dive-3-approach', server.url),
                                    {headers: {Authorization: `Bearer ${PILOT_TOKEN}`}})).json();
  assert.equal(stored.version, 1);
  assert.deepEqual(Object.keys(stored.dock.panels).sort(), ['cloud', 'distance', 'joints', 'left']);
  await signOut(context);
  await browser.close();

  // A second browser (one Chromium at a time on this machine): a fresh profile, no sign-in.
  browser = await openBrowser();
  await browser.page.goto(new URL('?layout=dive-3-approach', server.url).href);
  await waitForWindows(browser.page, ['cloud', 'distance', 'joints', 'left']);
  assert.deepEqual(await shownWindows(browser.page), ['cloud', 'distance', 'joints', 'left']);
  assert.equal(await browser.page.evaluate(() => document.body.dataset.layout), 'saved');
  // An unknown name is said, and a named layout shown instead.
  await browser.page.goto(new URL('?layout=no-such-layout', server.url).href);
  await browser.page.waitForFunction(
      () => /Layout "no-such-layout" not loaded/.test(document.getElementById('toast').textContent),
      null, {timeout: 10000});
  await waitForWindows(browser.page, LAYOUT_WINDOWS.control);
});

test('the joints window\'s side view draws the arm\'s chain and follows it', async (t) => {
  const {page} = browser;
  await page.goto(new URL('?layout=control', server.url).href);
  await page.waitForFunction(() => window.rovdepth.ctx.frame !== null, null, {timeout: 30000});
  if (await page.evaluate(() => !('arm' in window.rovdepth.ctx.frame))) {
    t.skip('the telemetry frames carry no "arm" (SERVER milestone s2)');
    return;
  }
  await page.click('#windows-button');
  await page.click('[data-window-toggle="joints"]');
  await page.keyboard.press('Escape');
  const chain = page.locator('[data-window="joints"] polyline.arm-chain');
  await page.waitForFunction(
      () => document.querySelector('[data-window="joints"] polyline.arm-chain')?.getAttribute('points'),
      null, {timeout: 15000});
  const first = await chain.getAttribute('points');
  const frames = await page.evaluate(() => window.rovdepth.ctx.frame.arm.frames.length);
  assert.equal(first.split(' ').length, frames, 'one point per frame of the chain');
  assert.equal(await page.locator('[data-window="joints"] .arm-joints circle').count(), frames);
  // The simulated arm sways: the chain moves within a few seconds.
  await page.waitForFunction(
      (was) => document.querySelector('[data-window="joints"] polyline.arm-chain').getAttribute('points') !== was,
      first, {timeout: 20000});
  await screenshot(page, 'joints-side-view.png');
});
