// The parameter widgets window in headless Chromium against the real server: widgets built
// from the server's schema, a change from the page seen by GET /api/v1/params, a script's PATCH
// shown on the widget within 1 s, refusals shown beside the widget with nothing changed, the
// matcher switch, a restart parameter, presets (save, apply, delete, a refused delete), and the
// observer: every control disabled with the reason, no write attempted, a forced one refused
// with 403 and the page saying so.
import assert from 'node:assert/strict';
import {after, before, test} from 'node:test';

import {openSignedInBrowser, screenshot, startServer} from './harness.mjs';

const PILOT_TOKEN = 'pilot-params-test-0123456789abcdef';
const OBSERVER_TOKEN = 'observer-params-test-0123456789abcdef';
// The bound: a change made elsewhere shows on the widget within a second.
const ELSEWHERE_SHOWN_MS = 1000;
const WRITE_METHODS = new Set(['PATCH', 'PUT', 'POST', 'DELETE']);

let server;
let browser;  // {context, page, close} of the pilot's browser

async function api(method, path, body, {token = PILOT_TOKEN, contentType = 'application/json'} = {}) {
  const response = await fetch(new URL(path, server.url), {
    method,
    headers: {
      authorization: `Bearer ${token}`,
      ...(body === undefined ? {} : {'content-type': contentType}),
    },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await response.text();
  return {status: response.status, body: text ? JSON.parse(text) : null};
}

async function getParams() {
  const answer = await api('GET', 'api/v1/params');
  assert.equal(answer.status, 200);
  return answer.body;
}

function patchParams(patch) {
  return api('PATCH', 'api/v1/params', patch, {contentType: 'application/merge-patch+json'});
}

async function waitFor(what, predicate, timeoutMs = 10000) {
  const start = Date.now();
  for (;;) {
    const value = await predicate();
    if (value) return value;
    if (Date.now() - start > timeoutMs) assert.fail(`${what}: not within ${timeoutMs} ms`);
    await new Promise((resolve) => setTimeout(resolve, 50));
  }
}

/**
 * Opens the control layout and signs in with `token` through the page's own sign-in;
 * `alone`: then closes every window but this one.
 */
async function openSignedIn(token, {alone = true} = {}) {
  const opened = await openSignedInBrowser(server.url, token);
  const {page} = opened;
  await page.locator('[data-window="params"] [name="/overlay/alpha"]')
      .waitFor({state: 'attached', timeout: 15000});
  if (alone) {
    // The video and cloud windows decode a stream each: on a shared, loaded machine their CPU
    // would be measured with this window's. The control layout itself is the layout tests'.
    await page.evaluate(() => {
      for (const id of window.rovdepth.dock.openWindows()) {
        if (id !== 'params') window.rovdepth.dock.close(id);
      }
    });
  }
  return opened;
}

const control = (page, pointer) => page.locator(`[data-window="params"] [name="${pointer}"]`);
const row = (page, pointer) => page.locator(`[data-window="params"] .param[data-pointer="${pointer}"]`);

/** Types into a number entry and commits it as a person does (Enter). */
async function enter(page, pointer, text) {
  const input = control(page, pointer);
  await input.fill(text);
  await input.press('Enter');
}

async function notBusy(page, pointer) {
  await page.waitForFunction(
      (p) => document.querySelector(`[data-window="params"] .param[data-pointer="${p}"]`)
          ?.getAttribute('aria-busy') !== 'true',
      pointer, {timeout: 10000});
}

before(async () => {
  server = await startServer(
      {env: {ROVDEPTH_PILOT_TOKEN: PILOT_TOKEN, ROVDEPTH_OBSERVER_TOKEN: OBSERVER_TOKEN}});
  browser = await openSignedIn(PILOT_TOKEN);
  await browser.page.waitForFunction(
      () => !document.querySelector('[data-window="params"] [name="/overlay/alpha"]').disabled,
      null, {timeout: 10000});
});

after(async () => {
  await browser?.close();
  await server?.stop();
});

test('every parameter of the server\'s schema has a control named by its pointer', async () => {
  const {page} = browser;
  const schema = (await api('GET', 'api/v1/params/schema')).body;
  const params = await getParams();
  const writable = [];
  const walk = (node, pointer) => {
    for (const [key, child] of Object.entries(node.properties ?? {})) {
      const childPointer = `${pointer}/${key}`;
      if (child['x-effect']) writable.push({pointer: childPointer, effect: child['x-effect'], unit: child['x-unit']});
      else if (!child.readOnly) walk(child, childPointer);
    }
  };
  walk(schema, '');
  assert.ok(writable.length > 40, `only ${writable.length} parameters in the schema`);
  const active = params.matcher.type;
  // One look at every row (a Playwright call per row would take a minute on a busy machine).
  const rows = await page.evaluate(() => Object.fromEntries(
      [...document.querySelectorAll('[data-window="params"] .param')].map((element) => {
        const input = element.querySelector('[name]');
        return [element.dataset.pointer, {
          named: input?.getAttribute('name'),
          count: document.querySelectorAll(`[data-window="params"] [name="${element.dataset.pointer}"]`).length,
          hidden: element.offsetParent === null,
          text: element.innerText,
          value: input?.type === 'checkbox' ? input.checked : input?.value,
        }];
      })));
  for (const {pointer, effect, unit} of writable) {
    const other = pointer.startsWith('/matcher/') && !pointer.startsWith(`/matcher/${active}/`) &&
        pointer !== '/matcher/type';
    const shown = rows[pointer];
    assert.ok(shown, `no widget for ${pointer}`);
    assert.equal(shown.named, pointer);
    assert.equal(shown.count, 1, `${shown.count} controls named ${pointer}`);
    assert.equal(shown.hidden, other, `${pointer}: ${other ? 'shown with the other matcher' : 'hidden'}`);
    if (other) continue;
    if (effect === 'rebuild') assert.match(shown.text, /applies after rebuild/, pointer);
    if (effect === 'restart') assert.match(shown.text, /applies after restart/, pointer);
    if (effect === 'live') assert.doesNotMatch(shown.text, /applies after/, pointer);
    if (unit) assert.ok(shown.text.includes(unit), `${pointer}: unit ${unit} not shown`);
    // The control shows the effective value.
    const value = pointer.split('/').slice(1).reduce((node, key) => node[key], params);
    assert.equal(String(shown.value), String(value),
                 `${pointer} shows ${shown.value}, the server has ${value}`);
  }
  // The proximity alarm's threshold is the pilot's, in the safety group.
  assert.equal(await page.locator('[data-window="params"] details[data-group="safety"] ' +
                                  '[name="/nearest_surface/alarm_distance_mm"]').count(), 1);
  // Read-only parts are listed with their value, not editable.
  const seed = control(page, '/source/seed');
  assert.equal(await seed.evaluate((e) => e.tagName), 'OUTPUT');
  assert.equal(await seed.textContent(), String(params.source.seed));
  await screenshot(page, 'dashboard_params_pilot.png');
  await screenshot(page, 'dashboard_params_window.png',
                   {clip: await page.locator('[data-window="params"]').boundingBox()});
});

test('a widget change is seen by GET /api/v1/params', async () => {
  const {page} = browser;
  const start = Date.now();
  await enter(page, '/overlay/alpha', '0.3');
  await waitFor('alpha 0.3 on the server', async () => (await getParams()).overlay.alpha === 0.3);
  console.log(`widget entry alpha=0.3 seen by GET /api/v1/params after ${Date.now() - start} ms`);
  await notBusy(page, '/overlay/alpha');
  assert.equal(await control(page, '/overlay/alpha').inputValue(), '0.3');
  // A toggle and a select too.
  const snow = (await getParams()).source.marine_snow;
  await control(page, '/source/marine_snow').setChecked(!snow);
  await waitFor('marine_snow toggled', async () => (await getParams()).source.marine_snow === !snow);
  await control(page, '/overlay/colormap').selectOption('colour-blind-safe');
  await waitFor('colour map', async () => (await getParams()).overlay.colormap === 'colour-blind-safe');
  await control(page, '/overlay/colormap').selectOption('rainbow');
  await waitFor('colour map back', async () => (await getParams()).overlay.colormap === 'rainbow');
});

test('a PATCH from a script shows on the widget within 1 s', async () => {
  const {page} = browser;
  const shownMs = [];
  for (const alpha of [0.8, 0.45, 0.7, 0.25]) {
    const start = Date.now();
    const answer = await patchParams({overlay: {alpha}});
    // The change exists once the server accepted it: the second counts from its answer (the
    // time the server took to answer is the server's, logged apart).
    const answered = Date.now();
    assert.equal(answer.status, 200, JSON.stringify(answer.body));
    await page.waitForFunction(
        (a) => document.querySelector('[data-window="params"] [name="/overlay/alpha"]').value === String(a),
        alpha, {timeout: 10000});
    const shown = Date.now();
    console.log(`script PATCH alpha=${alpha}: answered after ${answered - start} ms, ` +
                `on the widget ${shown - answered} ms after the answer (${shown - start} ms after the request)`);
    shownMs.push(shown - answered);
  }
  for (const ms of shownMs) assert.ok(ms < ELSEWHERE_SHOWN_MS, `shown ${ms} ms after the answer`);
});

test('an out-of-range entry shows the server\'s refusal and changes nothing', async () => {
  const {page} = browser;
  const before = await getParams();
  await enter(page, '/overlay/alpha', '1.5');
  const message = row(page, '/overlay/alpha').locator('.param-message');
  await message.waitFor({state: 'visible', timeout: 10000});
  assert.equal(await message.textContent(), 'Refused: expected at most 1 (got 1.5)');
  await notBusy(page, '/overlay/alpha');
  assert.equal(await control(page, '/overlay/alpha').inputValue(), String(before.overlay.alpha),
               'the widget returns to the effective value');
  // A cross-field rule: the server names the other end.
  await enter(page, '/overlay/min_distance_mm', '5000');
  const minMessage = row(page, '/overlay/min_distance_mm').locator('.param-message');
  await minMessage.waitFor({state: 'visible', timeout: 10000});
  assert.match(await minMessage.textContent(), /below \/overlay\/max_distance_mm = 1500/);
  await notBusy(page, '/overlay/min_distance_mm');
  assert.equal(await control(page, '/overlay/min_distance_mm').inputValue(),
               String(before.overlay.min_distance_mm));
  assert.deepEqual(await getParams(), before, 'a refused change changed something');
  await screenshot(page, 'dashboard_params_refused.png');
  // The next accepted change clears the refusal.
  await enter(page, '/overlay/alpha', '0.5');
  await waitFor('alpha 0.5', async () => (await getParams()).overlay.alpha === 0.5);
  await message.waitFor({state: 'hidden', timeout: 10000});
});

test('the matcher switch shows only the active matcher\'s settings', async () => {
  const {page} = browser;
  const first = (await getParams()).matcher.type;
  const other = first === 'elas' ? 'sgbm' : 'elas';
  await control(page, '/matcher/type').selectOption(other);
  await waitFor(`matcher ${other}`, async () => (await getParams()).matcher.type === other, 10000);
  await row(page, `/matcher/${other}/disp_max`).waitFor({state: 'visible', timeout: 10000});
  assert.equal(await row(page, `/matcher/${first}/disp_max`).isHidden(), true);
  // A rebuild: the row names the frame the new matcher's results start from, then that it did.
  await page.waitForFunction(
      () => /applied from frame \d+/.test(document.querySelector(
          '[data-window="params"] .param[data-pointer="/matcher/type"] .param-status').textContent),
      null, {timeout: 10000});
  // SGBM's block must be odd: the server's rule shows beside the widget.
  if (other === 'sgbm') {
    await enter(page, '/matcher/sgbm/block_size', '4');
    const message = row(page, '/matcher/sgbm/block_size').locator('.param-message');
    await message.waitFor({state: 'visible', timeout: 10000});
    assert.equal(await message.textContent(), 'Refused: expected an odd number (got 4)');
  }
  await control(page, '/matcher/type').selectOption(first);
  await waitFor(`matcher ${first}`, async () => (await getParams()).matcher.type === first, 10000);
  await row(page, `/matcher/${first}/disp_max`).waitFor({state: 'visible', timeout: 10000});
});

test('a restart parameter is saved and named as waiting for the restart', async () => {
  const {page} = browser;
  const port = (await getParams()).server.port;
  await enter(page, '/server/port', String(port + 1));
  await waitFor('port saved', async () => (await getParams()).server.port === port + 1);
  const note = page.locator('[data-window="params"] .params-restart');
  await note.waitFor({state: 'visible', timeout: 10000});
  assert.match(await note.textContent(), /restart.*\/server\/port/);
  assert.match(await row(page, '/server/port').innerText(), /changed: applies after restart/);
  await enter(page, '/server/port', String(port));
  await waitFor('port back', async () => (await getParams()).server.port === port);
  await note.waitFor({state: 'hidden', timeout: 10000});
});

test('presets: save current as, apply, delete; a refusal is shown', async () => {
  const {page} = browser;
  const panel = page.locator('[data-window="params"]');
  await patchParams({overlay: {alpha: 0.35}, source: {haze: 0.4}});
  await page.waitForFunction(
      () => document.querySelector('[data-window="params"] [name="/overlay/alpha"]').value === '0.35');

  await panel.locator('.preset-name').fill('bad name');
  await panel.locator('.preset-save button[type="submit"]').click();
  assert.match(await panel.locator('.preset-message').textContent(), /not a preset name/);

  await panel.locator('.preset-name').fill('params-test');
  await panel.locator('.preset-save button[type="submit"]').click();
  await panel.locator('.preset[data-preset="params-test"]').waitFor({timeout: 10000});
  const saved = (await api('GET', 'api/v1/presets/params-test')).body;
  assert.equal(saved.patch.overlay.alpha, 0.35);
  assert.equal(saved.patch.source.haze, 0.4);
  assert.equal(saved.patch.server, undefined, 'restart parameters are not in a preset');

  await patchParams({overlay: {alpha: 0.9}, source: {haze: 0.7}});
  await page.waitForFunction(
      () => document.querySelector('[data-window="params"] [name="/overlay/alpha"]').value === '0.9');
  await panel.locator('.preset[data-preset="params-test"] [data-action="apply"]').click();
  await waitFor('preset applied', async () => {
    const now = await getParams();
    return now.overlay.alpha === 0.35 && now.source.haze === 0.4;
  });
  await page.waitForFunction(
      () => document.querySelector('[data-window="params"] [name="/overlay/alpha"]').value === '0.35');
  assert.match(await panel.locator('.preset-message').textContent(), /Applied params-test: changed .*\/overlay\/alpha/);

  // Delete asks once more, then deletes.
  const remove = panel.locator('.preset[data-preset="params-test"] [data-action="delete"]');
  await remove.click();
  assert.equal(await remove.textContent(), 'Confirm delete');
  await remove.click();
  await panel.locator('.preset[data-preset="params-test"]').waitFor({state: 'detached', timeout: 10000});
  assert.equal((await api('GET', 'api/v1/presets/params-test')).status, 404);

  // A preset the server refuses to apply (its min_distance_mm is no longer below the max):
  // the refusal is shown and nothing changes.
  assert.equal((await api('PUT', 'api/v1/presets/near-range', {overlay: {min_distance_mm: 1000}})).status, 201);
  // Reopened, the window reads the presets at once (else within its 15 s refresh).
  await page.evaluate(() => window.rovdepth.dock.close('params'));
  await page.evaluate(() => window.rovdepth.dock.open('params'));
  await panel.locator('.preset[data-preset="near-range"]').waitFor({timeout: 10000});
  assert.equal((await patchParams({overlay: {max_distance_mm: 800}})).status, 200);
  const before = await getParams();
  await panel.locator('.preset[data-preset="near-range"] [data-action="apply"]').click();
  await page.waitForFunction(
      () => document.querySelector('[data-window="params"] .preset-message')?.classList.contains('is-refused'),
      null, {timeout: 10000});
  assert.equal(await panel.locator('.preset-message').textContent(),
               'Preset near-range not applied: /overlay/min_distance_mm: Refused: expected below ' +
               '/overlay/max_distance_mm = 800.0 (got 1000)');
  assert.deepEqual(await getParams(), before, 'a refused preset changed something');
  assert.equal((await patchParams({overlay: {max_distance_mm: 1500}})).status, 200);
  assert.equal((await api('DELETE', 'api/v1/presets/near-range')).status, 204);
});

/** Moves a slider through `values` as a drag does (input events), then releases it. */
function drag(page, pointer, values) {
  return page.evaluate(({pointer, values}) => {
    const slider = document.querySelector(
        `[data-window="params"] .param-slider[data-pointer="${pointer}"]`);
    for (const value of values) {
      slider.value = String(value);
      slider.dispatchEvent(new Event('input', {bubbles: true}));
    }
    slider.dispatchEvent(new Event('change', {bubbles: true}));
  }, {pointer, values});
}

test('sliders: a live one follows the drag one PATCH at a time, a rebuild one sends on release', async () => {
  const {page} = browser;
  const patches = [];
  const onRequest = (request) => {
    if (request.method() === 'PATCH') patches.push(JSON.parse(request.postData()));
  };
  page.on('request', onRequest);
  try {
    const positions = Array.from({length: 20}, (_, i) => (i + 1) * 0.03);
    await drag(page, '/overlay/alpha', positions);
    await waitFor('alpha 0.6', async () => (await getParams()).overlay.alpha === 0.6);
    await notBusy(page, '/overlay/alpha');
    // The first position goes at once; the 19 after it, moved while it was in flight, are
    // coalesced into the newest one.
    assert.deepEqual(patches, [{overlay: {alpha: 0.03}}, {overlay: {alpha: 0.6}}]);
    assert.equal(await control(page, '/overlay/alpha').inputValue(), '0.6');

    patches.length = 0;
    await drag(page, '/rectification/alpha', [0.1, 0.2, 0.3, 0.4]);
    await waitFor('rectification alpha 0.4', async () => (await getParams()).rectification.alpha === 0.4, 10000);
    assert.deepEqual(patches, [{rectification: {alpha: 0.4}}], 'a rebuild parameter is sent once, on release');
    await drag(page, '/rectification/alpha', [0]);
    await waitFor('rectification alpha 0', async () => (await getParams()).rectification.alpha === 0, 10000);
  } finally {
    page.off('request', onRequest);
  }
});

test('closed and reopened, the window starts afresh and follows the server again', async () => {
  const {page} = browser;
  await page.evaluate(() => window.rovdepth.dock.close('params'));
  await page.locator('[data-window="params"]').waitFor({state: 'detached', timeout: 10000});
  const alpha = 0.65;
  assert.equal((await patchParams({overlay: {alpha}})).status, 200);
  await page.evaluate(() => window.rovdepth.dock.open('params'));
  await page.waitForFunction(
      (a) => document.querySelector('[data-window="params"] [name="/overlay/alpha"]')?.value === String(a),
      alpha, {timeout: 10000});
  assert.equal(await page.locator('[data-window="params"]').count(), 1);
  assert.equal(await control(page, '/overlay/alpha').count(), 1);
  const patches = [];
  const onRequest = (request) => {
    if (request.method() === 'PATCH') patches.push(request.postData());
  };
  page.on('request', onRequest);
  await enter(page, '/overlay/alpha', '0.55');
  await waitFor('alpha 0.55', async () => (await getParams()).overlay.alpha === 0.55);
  await notBusy(page, '/overlay/alpha');
  page.off('request', onRequest);
  assert.equal(patches.length, 1, 'one window, one PATCH');
});

test('the pilot records the dive from the status window, and stops it', async () => {
  const {page} = browser;
  await page.evaluate(() => window.rovdepth.dock.open('status'));
  const recorder = page.locator('[data-window="status"] .status-recording');
  const button = recorder.locator('button[name="recording"]');
  await waitFor('the Record button', async () => (await button.textContent()) === 'Record' && !(await button.isDisabled()));
  await button.click();
  await waitFor('REC shown', async () => (await recorder.locator('strong').textContent()) === 'REC');
  const running = await api('GET', 'api/v1/recording');
  assert.equal(running.body.recording, true);
  await waitFor('frames counted', async () => /: [1-9]\d* frames/.test(await recorder.locator('.status-detail').textContent()));
  await screenshot(page, 'dashboard_status_recording.png');
  await button.click();
  await waitFor('stopped', async () => (await recorder.locator('strong').textContent()) === 'not recording');
  const stopped = await waitFor('the recording complete', async () => {
    const state = await api('GET', 'api/v1/recording');
    return state.body.last?.state === 'complete' ? state : null;
  });
  assert.equal(stopped.body.recording, false);
  assert.ok(stopped.body.last.frames > 0);
  assert.match(await recorder.locator('.status-detail').textContent(), /^last: .*\d+ frames/);
  await page.evaluate(() => window.rovdepth.dock.close('status'));
});

test('observer: every control disabled, the reason shown, no write attempted; a forced one gets 403', async () => {
  await browser.close();
  browser = null;
  const observer = await openSignedIn(OBSERVER_TOKEN);
  try {
    const {page} = observer;
    const writes = [];
    page.on('request', (request) => {
      if (WRITE_METHODS.has(request.method()) && !request.url().endsWith('/api/v1/session'))
        writes.push(`${request.method()} ${request.url()}`);
    });
    const panel = page.locator('[data-window="params"]');
    await page.waitForFunction(() => window.rovdepth.ctx.session?.role === 'observer' ||
                                   window.rovdepth.ctx.session?.canWrite === false, null, {timeout: 10000});
    await panel.locator('.params-readonly').waitFor({state: 'visible', timeout: 10000});
    const reason = await page.evaluate(() => window.rovdepth.ctx.session.readOnlyReason);
    assert.ok(reason, 'the session gives no reason');
    assert.equal(await panel.locator('.params-readonly').textContent(), reason);
    const enabled = await panel.locator('input:not([disabled]), select:not([disabled]), button:not([disabled])').count();
    assert.equal(enabled, 0, `${enabled} controls enabled for an observer`);
    assert.ok(await panel.locator('input[name^="/"]:disabled').count() > 40);
    await screenshot(page, 'dashboard_params_observer.png');
    await page.waitForTimeout(1000);
    assert.deepEqual(writes, [], 'the page wrote for an observer');

    // Forced open from outside: the server refuses and the page says so.
    const before = await getParams();
    await control(page, '/overlay/alpha').evaluate((input) => {
      input.disabled = false;
    });
    const refusal = page.waitForResponse(
        (response) => response.request().method() === 'PATCH', {timeout: 10000});
    await enter(page, '/overlay/alpha', '0.95');
    assert.equal((await refusal).status(), 403);
    const message = row(page, '/overlay/alpha').locator('.param-message');
    await message.waitFor({state: 'visible', timeout: 10000});
    assert.match(await message.textContent(), /^Refused: .*observer.*\(403\)$/);
    await page.waitForFunction(() => /403/.test(document.getElementById('toast')?.textContent ?? ''),
                               null, {timeout: 10000});
    assert.equal(await control(page, '/overlay/alpha').inputValue(), String(before.overlay.alpha));
    assert.deepEqual(await getParams(), before);
    // Nor may an observer record: the button says why and stays disabled.
    await page.evaluate(() => window.rovdepth.dock.open('status'));
    const record = page.locator('[data-window="status"] button[name="recording"]');
    await record.waitFor({state: 'attached', timeout: 10000});
    assert.equal(await record.isDisabled(), true);
    assert.equal(await record.getAttribute('title'), reason);
  } finally {
    await observer.close();
  }
});
