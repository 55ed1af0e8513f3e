// The pilot page: wires the status poller, the safety assessment, the video stream and the
// legend, and redraws the instruments ten times a second (ages keep growing between polls).

import {COLORMAP_URL, colourAt, cssColour, parseColormap, scalePosition} from './colormap.js';
import {byId, make, setAttr, setClass, setText} from './dom.js';
import {formatAge, formatMm, formatNumber, formatReadable} from './format.js';
import {Legend} from './legend.js';
import {Level, STATUS_MAX_AGE_MS, StatusWatch} from './safety.js';
import {StatusPoller} from './status.js';
import {StreamState, StreamView} from './stream.js';

const REDRAW_PERIOD_MS = 100;
// The screen-reader announcement of the distance: at most this often, and only on this change.
const ANNOUNCE_PERIOD_MS = 3000;
const ANNOUNCE_CHANGE_MM = 10;
const COLORMAP_RETRY_MS = 2000;

const ui = {
  body: document.body,
  source: byId('source'),
  matcher: byId('matcher'),
  frame: byId('frame'),
  link: byId('link'),
  linkText: byId('link-text'),
  alertTitle: byId('alert-title'),
  alertDetail: byId('alert-detail'),
  alertMore: byId('alert-more'),
  alertAnnounce: byId('alert-announce'),
  videoStateTitle: byId('video-state-title'),
  videoStateDetail: byId('video-state-detail'),
  distanceNumber: byId('distance-number'),
  distanceUnit: byId('distance-unit'),
  distanceReadable: byId('distance-readable'),
  distanceSwatch: byId('distance-swatch'),
  distanceState: byId('distance-state'),
  distanceAnnounce: byId('distance-announce'),
  fps: byId('fps'),
  latency: byId('latency'),
  latencyP95: byId('latency-p95'),
  valid: byId('valid'),
  stereoAge: byId('stereo-age'),
  armAge: byId('arm-age'),
  drops: byId('drops'),
  videoText: byId('video-text'),
  joints: byId('joints'),
  toolX: byId('tool-x'),
  toolY: byId('tool-y'),
  toolZ: byId('tool-z'),
};

const watch = new StatusWatch();
const legend = new Legend(byId('legend'));
let streamState = {state: StreamState.WAITING, detail: 'waiting for video'};
let connectionWasLost = false;
let announced = {key: '', distanceMm: NaN, atMs: -Infinity, alertKey: ''};
// Stops from shared/colormap.json once loaded; null until then.
let sharedColormap = null;

async function loadSharedColormap() {
  try {
    const response = await fetch(COLORMAP_URL, {cache: 'no-cache'});
    if (!response.ok) throw new Error(`HTTP ${response.status}`);
    sharedColormap = parseColormap(await response.json());
  } catch {
    setTimeout(loadSharedColormap, COLORMAP_RETRY_MS);
  }
}

/** The stops in force: the shared file's (the server's colouriser follows it), else built-in. */
function currentColormap() {
  if (sharedColormap !== null) return sharedColormap;
  return {...parseColormap(null), error: `${COLORMAP_URL} not loaded; built-in stops shown`};
}

const stream = new StreamView(byId('stream'), {
  url: 'stream/overlay.mjpg',
  onState: (state, detail) => {
    streamState = {state, detail};
  },
});

const poller = new StatusPoller({
  url: 'api/v1/status',
  onStatus: (status) => {
    watch.accept(status, performance.now());
    stream.noteServerSequence(status.frame?.sequence);
    // The stream connection most likely died with the server: do not wait for its back-off.
    if (connectionWasLost) {
      connectionWasLost = false;
      stream.restart('connection restored');
    }
  },
  onFailure: (reason) => {
    watch.fail(reason, performance.now());
    connectionWasLost = true;
  },
});

function redraw() {
  const now = performance.now();
  const verdict = watch.assess(now);
  const status = watch.status;
  // A long silence means the stream connection probably died too (a failure sets this as well).
  if (verdict.sinceStatusMs > STATUS_MAX_AGE_MS) connectionWasLost = true;
  setAttr(ui.body, 'data-level', verdict.level);
  setClass(ui.body, 'untrusted', !verdict.trusted);
  drawAlerts(verdict);
  drawLink(verdict);
  drawVideoState(verdict);
  drawDistance(status, verdict, now);
  drawLegend(status, verdict);
  drawFigures(status, verdict);
  drawArm(status);
}

function drawAlerts(verdict) {
  const [first, ...rest] = verdict.banners;
  setText(ui.alertTitle, first ? first.title : 'LIVE');
  setText(ui.alertDetail, first ? first.detail : 'stereo frame and arm pose are current');
  setAttr(byId('alerts'), 'data-level', first ? first.level : Level.OK);
  // Rebuild the extra lines only when they change; ages inside them tick every redraw.
  const lines = rest.map((b) => `${b.title} — ${b.detail}`);
  const items = ui.alertMore.children;
  while (items.length > lines.length) items[items.length - 1].remove();
  lines.forEach((line, i) => {
    if (i >= items.length) ui.alertMore.append(make('li'));
    setText(items[i], line);
    setAttr(items[i], 'data-level', rest[i].level);
  });
  // Announce when the set of problems changes, not every time an age ticks.
  const alertKey = verdict.banners.map((b) => b.title).join('|');
  if (alertKey !== announced.alertKey) {
    announced.alertKey = alertKey;
    setText(
        ui.alertAnnounce,
        first ? verdict.banners.map((b) => `${b.title}: ${b.detail}`).join('. ') : 'Live.');
  }
}

function drawLink(verdict) {
  const text = {
    waiting: 'connecting',
    lost: 'offline',
    nosignal: 'no signal',
    stale: 'stale',
    warning: 'live',
    ok: 'live'
  }[verdict.level];
  setText(ui.linkText, text);
  setAttr(ui.link, 'data-level', verdict.level);
}

function drawVideoState(verdict) {
  const {state, detail} = streamState;
  let title = '';
  let text = detail;
  if (state === StreamState.WAITING || (state === StreamState.RECONNECTING && !stream.everLive))
    title = 'WAITING FOR VIDEO';
  else if (state === StreamState.RECONNECTING)
    title = 'VIDEO LOST — RECONNECTING';
  else if (state === StreamState.FROZEN)
    title = 'VIDEO FROZEN — RECONNECTING';
  else if (!verdict.trusted && verdict.banners.length > 0) {
    title = 'NOT LIVE';
    text = verdict.banners[0].title.toLowerCase();
  }
  // A picture that is there but not current gets a corner badge: the pilot may still look at it.
  setClass(byId('video-state'), 'corner', title === 'NOT LIVE');
  setText(ui.videoStateTitle, title);
  setText(ui.videoStateDetail, title ? text : '');
  setAttr(byId('video'), 'data-stream', state);
  setClass(byId('video-state'), 'visible', title !== '');
  setText(ui.videoText, state === StreamState.LIVE ? 'live' : state);
}

function drawDistance(status, verdict, now) {
  const mm = status?.nearest_surface_mm;
  const hasNumber = Number.isFinite(mm);
  setText(ui.distanceNumber, hasNumber ? String(Math.round(mm)) : '—');
  setText(ui.distanceUnit, hasNumber ? 'mm' : '');
  setText(ui.distanceReadable, hasNumber ? formatReadable(mm) : '');
  const readout = byId('readout');
  setClass(readout, 'untrusted', !verdict.trusted);
  setClass(readout, 'no-number', !hasNumber);

  const overlay = status?.overlay ?? {};
  const {stops} = currentColormap();
  const t = scalePosition(mm, overlay.min_distance_mm, overlay.max_distance_mm);
  const swatch =
      verdict.trusted && Number.isFinite(t) ? cssColour(colourAt(stops, t)) : 'transparent';
  // Compared with our own last value: the style property reads back in another notation.
  if (ui.distanceSwatch.dataset.colour !== swatch) {
    ui.distanceSwatch.dataset.colour = swatch;
    ui.distanceSwatch.style.backgroundColor = swatch;
  }

  let state;
  if (status === null)
    state = 'NO DATA';
  else if (verdict.trusted)
    state = hasNumber ? 'LIVE' : 'NO READING — too few valid points';
  else
    state = `NOT CURRENT — ${verdict.banners[0].short}`;
  setText(ui.distanceState, state);

  // Screen readers: say state changes at once, distance changes at a calm pace.
  const key = `${verdict.trusted}|${hasNumber}`;
  const changed = key !== announced.key;
  const moved = hasNumber && !(Math.abs(mm - announced.distanceMm) < ANNOUNCE_CHANGE_MM);
  if (changed || (moved && now - announced.atMs > ANNOUNCE_PERIOD_MS)) {
    announced = {...announced, key, distanceMm: hasNumber ? mm : NaN, atMs: now};
    const words = !verdict.trusted ?
        `Distance not current${hasNumber ? `, last ${formatMm(mm)}` : ''}.` :
        hasNumber                        ? `Nearest surface ${formatMm(mm)}.` :
                                           'No distance reading.';
    setText(ui.distanceAnnounce, words);
  }
}

function drawLegend(status, verdict) {
  if (status === null) return;
  const overlay = status.overlay ?? {};
  const {stops, error} = currentColormap();
  legend.update({
    minMm: overlay.min_distance_mm,
    maxMm: overlay.max_distance_mm,
    alpha: overlay.alpha,
    stops,
    error
  });
  legend.setMarker(status.nearest_surface_mm, verdict.trusted);
}

function drawFigures(status, verdict) {
  if (status === null) return;
  setText(byId('source'), String(status.source ?? '—'));
  setText(byId('matcher'), String(status.matcher ?? '—'));
  const frame = status.frame ?? {};
  setText(
      ui.frame,
      Number.isFinite(frame.width) ? `${frame.width}×${frame.height} #${frame.sequence ?? '?'}` :
                                     '—');
  setText(ui.fps, formatNumber(status.fps, 1));
  const latency = status.latency_ms ?? {};
  setText(ui.latency, Number.isFinite(latency.last) ? `${Math.round(latency.last)} ms` : '—');
  setText(ui.latencyP95, Number.isFinite(latency.p95) ? `${Math.round(latency.p95)} ms` : '—');
  setText(
      ui.valid,
      Number.isFinite(status.valid_pixel_fraction) ?
          `${Math.round(status.valid_pixel_fraction * 100)} %` :
          '—');
  const fresh = status.fresh ?? {};
  const since = Math.max(0, verdict.sinceStatusMs);
  setText(
      ui.stereoAge,
      Number.isFinite(fresh.stereo_age_ms) ? `${Math.round(fresh.stereo_age_ms + since)} ms` : '—');
  setText(
      ui.armAge, Number.isFinite(fresh.arm_age_ms) ? `${Math.round(fresh.arm_age_ms)} ms` : '—');
  setClass(ui.stereoAge, 'bad', fresh.stereo !== true);
  setClass(ui.armAge, 'bad', fresh.arm !== true);
  const drops = status.drops;
  setText(
      ui.drops,
      drops && typeof drops === 'object' ?
          Object.values(drops)
              .reduce((sum, n) => sum + (Number.isFinite(n) ? n : 0), 0)
              .toString() :
          '—');
  setAttr(
      ui.drops, 'title',
      drops && typeof drops === 'object' ?
          Object.entries(drops).map(([stage, n]) => `${stage} ${n}`).join(', ') :
          '');
}

function signed(value, decimals) {
  // A real minus sign: the hyphen is easy to miss at a distance.
  return Number.isFinite(value) ? value.toFixed(decimals).replace('-', '−') : '—';
}

function drawArm(status) {
  if (status === null) return;
  const joints = Array.isArray(status.joints_deg) ? status.joints_deg : [];
  const outside =
      new Set(Array.isArray(status.joints_outside_limits) ? status.joints_outside_limits : []);
  setClass(ui.joints.closest('table'), 'empty', joints.length === 0);
  const rows = ui.joints.rows;
  while (rows.length > joints.length) ui.joints.deleteRow(-1);
  joints.forEach((deg, i) => {
    if (i >= rows.length) {
      const row = ui.joints.insertRow();
      row.append(make('th', '', `J${i + 1}`), make('td'), make('td', 'joint-flag'));
      setAttr(row.cells[0], 'scope', 'row');
    }
    const row = rows[i];
    setText(row.cells[1], `${signed(deg, 1)}°`);
    setText(row.cells[2], outside.has(i) ? 'LIMIT' : '');
    setClass(row, 'outside', outside.has(i));
  });
  const position = status.tool_in_base?.position_mm;
  const [x, y, z] = Array.isArray(position) ? position : [];
  setText(ui.toolX, signed(x, 1));
  setText(ui.toolY, signed(y, 1));
  setText(ui.toolZ, signed(z, 1));
}

loadSharedColormap();
stream.start();
poller.start();
redraw();
setInterval(redraw, REDRAW_PERIOD_MS);
