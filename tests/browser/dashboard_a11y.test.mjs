// Accessibility of the dashboard in headless Chromium: axe-core finds no serious or critical
// violation in any named layout (nor with the menus, the key help or the sign-in panel open),
// and every text has a contrast of at least 4.5:1 against its background (axe's color-contrast,
// which checks each text node against what is painted behind it).
import assert from 'node:assert/strict';
import {createRequire} from 'node:module';
import test, {after, before} from 'node:test';

import {openBrowser, startServer} from './harness.mjs';

const require = createRequire(import.meta.url);
const AXE = require.resolve('axe-core/axe.min.js');

let server;
let browser;

before(async () => {
  server = await startServer();
  browser = await openBrowser();
});

after(async () => {
  await browser?.close();
  const ended = await server?.stop();
  assert.deepEqual(ended, {code: 0, signal: null}, server?.stderr.join('\n'));
});

/** axe over the whole page: {serious: [...], contrast: [...], incompleteContrast: n}. */
async function audit(page) {
  if (!(await page.evaluate(() => typeof window.axe === 'object')))
    await page.addScriptTag({path: AXE});
  const result = await page.evaluate(async () => {
    const r = await window.axe.run(document, {resultTypes: ['violations', 'incomplete']});
    const brief = (v) => ({
      id: v.id,
      impact: v.impact,
      help: v.help,
      nodes: v.nodes.slice(0, 5).map((n) => `${n.target.join(' ')}: ${n.failureSummary}`),
    });
    // What axe leaves undecided (a background it cannot see for certain: overlapping boxes,
    // translucent layers) is measured here: the text's colour over its ancestors' background
    // colours composited bottom-up.
    const parse = (css) => {
      const m = css.match(/rgba?\(([\d.]+),? ([\d.]+),? ([\d.]+)(?:,? \/? ?([\d.]+))?\)/);
      return m ? [Number(m[1]), Number(m[2]), Number(m[3]), m[4] === undefined ? 1 : Number(m[4])] : null;
    };
    const over = (top, bottom) => [0, 1, 2].map((i) => top[i] * top[3] + bottom[i] * (1 - top[3])).concat(1);
    const luminance = (c) => {
      const [r, g, b] = c.slice(0, 3).map((v) => {
        v /= 255;
        return v <= 0.03928 ? v / 12.92 : ((v + 0.055) / 1.055) ** 2.4;
      });
      return 0.2126 * r + 0.7152 * g + 0.0722 * b;
    };
    const measured = [];
    for (const v of r.incomplete.filter((v) => v.id === 'color-contrast')) {
      for (const node of v.nodes) {
        const element = document.querySelector(node.target[0]);
        if (!element) continue;
        const layers = [];
        for (let e = element; e; e = e.parentElement) {
          const bg = parse(getComputedStyle(e).backgroundColor);
          if (bg && bg[3] > 0) layers.push(bg);
          if (bg && bg[3] >= 1) break;
        }
        let background = [255, 255, 255, 1];
        for (const layer of layers.reverse()) background = over(layer, background);
        const text = over(parse(getComputedStyle(element).color), background);
        const [a, b] = [luminance(text), luminance(background)];
        const ratio = (Math.max(a, b) + 0.05) / (Math.min(a, b) + 0.05);
        measured.push({target: node.target.join(' '), ratio: Math.round(ratio * 100) / 100});
      }
    }
    return {violations: r.violations.map(brief), measured};
  });
  return {
    serious: result.violations.filter((v) => v.impact === 'serious' || v.impact === 'critical'),
    contrast: result.violations.filter((v) => v.id === 'color-contrast'),
    measured: result.measured,
  };
}

function assertClean(what, result) {
  assert.deepEqual(result.contrast, [], `${what}: text below 4.5:1\n${JSON.stringify(result.contrast, null, 2)}`);
  assert.deepEqual(result.serious, [], `${what}: ${JSON.stringify(result.serious, null, 2)}`);
  const low = result.measured.filter((m) => m.ratio < 4.5);
  assert.deepEqual(low, [], `${what}: text below 4.5:1 where axe could not decide`);
  if (result.measured.length)
    console.log(`${what}: ${result.measured.length} text(s) axe left undecided measured here, the lowest ${
        Math.min(...result.measured.map((m) => m.ratio))}:1`);
}

async function settle(page) {
  // Windows draw what they have; the status and telemetry arrive.
  await page.waitForFunction(() => window.rovdepth?.ctx?.status !== null, null, {timeout: 30000})
      .catch(() => {});
  await page.waitForTimeout(1500);
}

for (const name of ['control', 'approach', 'fine']) {
  test(`the ${name} layout: no serious or critical axe violation, every text at 4.5:1 or more`, async () => {
    const {page} = browser;
    await page.goto(new URL(`?layout=${name}`, server.url).href);
    await settle(page);
    assertClean(name, await audit(page));
  });
}

test('menus, the key help and the sign-in panel open: no serious violation, text at 4.5:1', async () => {
  const {page} = browser;
  await page.goto(new URL('?layout=control', server.url).href);
  await settle(page);
  await page.click('#windows-button');
  await page.click('[data-window-toggle="status"]');
  await page.click('[data-window-toggle="joints"]');
  assertClean('Windows menu open, status and joints windows', await audit(page));
  await page.keyboard.press('Escape');
  await page.click('#layout-button');
  await page.locator('#layout-saved li').first().waitFor({timeout: 5000});
  assertClean('Layout menu open', await audit(page));
  await page.click('#layout-button');
  await page.click('#help-button');
  await page.locator('#help').waitFor({state: 'visible'});
  assertClean('key help open', await audit(page));
  await page.keyboard.press('Escape');
  await page.click('#access-action');
  await page.locator('#signin').waitFor({state: 'visible'});
  await page.fill('#signin-token', 'not-the-token-0123456789');
  await page.click('#signin-submit');
  await page.waitForFunction(
      () => document.getElementById('signin-notice').textContent.startsWith('Refused'), null,
      {timeout: 5000});
  assertClean('sign-in panel with a refusal', await audit(page));
});
