// The overlay window, the pilot's AR view: the camera image coloured by distance from the tool
// tip, with the nearest-surface readout OF THE FRAME ON SCREEN (the part's own headers, its
// sequence shown beside the number), a marker where that surface is, the proximity alarm, the
// legend whose ends are the range's handles, the opacity slider, keys and snapshots.

import {colourAt, cssColour, scalePosition, selectColormap} from '../colormap.js';
import {make, setAttr, setClass, setText} from '../dom.js';
import {formatMm, formatReadable} from '../format.js';
import {Legend} from '../legend.js';
import {alarmView, CoalescedSender, containRect, frameDistance, markerPosition, readoutView, refusalText, snapshotFileName, stepAlpha, stepRange,} from '../stream.js';

import {createVideoView} from './video.js';

export const WINDOW = {id: 'overlay', title: 'Overlay'};

const PARAMS_PATH = 'api/v1/params';
const SOUND_KEY = 'rovdepth.alarmSound';
const BEEP_PERIOD_MS = 700;
// The screen-reader announcement of the distance: at most this often, and only on this change.
const ANNOUNCE_PERIOD_MS = 3000;
const ANNOUNCE_CHANGE_MM = 10;
const SNAPSHOTS = [
  {kind: 'overlay', path: 'api/v1/snapshot/overlay.jpg'},
  {kind: 'distance', path: 'api/v1/snapshot/distance.png'},
  {kind: 'cloud', path: 'api/v1/snapshot/cloud.ply'},
];

export function mountWindow(root, ctx) {
  root.classList.add('video-window', 'overlay-window');
  // The view calls back while it is being built; drawing waits until everything exists.
  let ready = false;
  let drawing = false;
  const video = createVideoView(root, ctx, {
    path: 'stream/overlay.mjpg',
    caption: 'Overlay: camera image coloured by distance from the tool tip',
    ids: {view: 'video', canvas: 'stream', state: 'video-state', stateTitle: 'video-state-title',
          stateDetail: 'video-state-detail'},
    onFrame: () => redraw(),
    onRedraw: () => redraw(),
  });

  // ---- the marker on the image ----
  const marker = make('div', 'vw-marker');
  setAttr(marker, 'aria-hidden', 'true');
  marker.hidden = true;
  video.stage.append(marker);
  const alarmBanner = make('div', 'vw-alarm-banner');
  alarmBanner.hidden = true;
  video.stage.append(alarmBanner);

  // ---- the side column: readout, alarm, legend ----
  const side = make('div', 'ow-side');
  const readout = make('section', 'readout');
  readout.id = 'readout';
  setAttr(readout, 'aria-labelledby', 'readout-title');
  const readoutTitle = make('h2', 'readout-title', 'Nearest surface ');
  readoutTitle.id = 'readout-title';
  readoutTitle.append(make('span', 'h2-sub', 'to tool tip'));
  const distance = make('div', 'distance');
  distance.id = 'distance';
  const number = make('span', 'distance-number', '—');
  number.id = 'distance-number';
  const unit = make('span', 'distance-unit');
  unit.id = 'distance-unit';
  distance.append(number, ' ', unit);
  const sequence = make('div', 'distance-sequence');
  sequence.id = 'distance-sequence';
  setAttr(sequence, 'title', 'the frame on screen, whose distance this is');
  const sub = make('div', 'distance-sub');
  const swatch = make('span', 'swatch');
  swatch.id = 'distance-swatch';
  setAttr(swatch, 'aria-hidden', 'true');
  const readable = make('span', 'distance-readable');
  readable.id = 'distance-readable';
  sub.append(swatch, readable);
  const stateLine = make('div', 'distance-state', 'no data');
  stateLine.id = 'distance-state';
  const alarmLine = make('div', 'distance-alarm');
  alarmLine.id = 'distance-alarm';
  // Not a live region itself: it changes ten times a second. The announcer speaks.
  const announce = make('p', 'sr-only');
  setAttr(announce, 'aria-live', 'polite');
  const alarmAnnounce = make('p', 'sr-only');
  setAttr(alarmAnnounce, 'role', 'alert');
  readout.append(readoutTitle, distance, sequence, sub, stateLine, alarmLine, announce, alarmAnnounce);

  const legendRoot = make('aside', 'legend');
  legendRoot.id = 'legend';
  setAttr(legendRoot, 'aria-label', 'Distance colour scale');
  const legend = new Legend(legendRoot);
  legend.enableHandles((which, patch, final) => change(patch, final));
  side.append(readout, legendRoot);
  video.body.append(side);

  // ---- toolbar: opacity, snapshot, sound ----
  const alphaLabel = make('label', 'ow-alpha');
  const alphaText = make('span', 'ow-alpha-text', 'Opacity');
  const alpha = make('input', 'ow-alpha-input');
  Object.assign(alpha, {type: 'range', min: '0', max: '1', step: '0.05'});
  alpha.name = '/overlay/alpha';
  setAttr(alpha, 'aria-label', 'Overlay opacity');
  const alphaValue = make('output', 'ow-alpha-value', '—');
  alphaLabel.append(alphaText, alpha, alphaValue);
  const snapshot = make('button', 'ow-button ow-snapshot', 'Snapshot');
  snapshot.type = 'button';
  setAttr(snapshot, 'aria-label', 'Snapshot: download the overlay JPEG, the distance PNG and the point cloud PLY');
  const soundLabel = make('label', 'ow-sound');
  const sound = make('input', 'ow-sound-input');
  sound.type = 'checkbox';
  soundLabel.append(sound, make('span', '', 'Alarm sound'));
  const message = make('span', 'ow-message');
  setAttr(message, 'role', 'status');
  const readOnly = make('span', 'ow-readonly');
  readOnly.id = 'overlay-readonly';
  readOnly.hidden = true;
  video.tools.append(alphaLabel, snapshot, soundLabel, readOnly, message);

  // ---- parameter changes: one request at a time, the newest value next ----
  let local = {};  // values changed here and not yet confirmed by a params document
  const sender = new CoalescedSender(
      (value) => ctx.api.request('PATCH', PARAMS_PATH, {overlay: value},
                                 {contentType: 'application/merge-patch+json'}),
      (result, value) => {
        if (result.ok) {
          setText(message, '');
          ctx.paramsChanged?.();
        } else {
          const text = refusalText(result);
          setText(message, text);
          ctx.notify?.(text, 'error');
          // Refused: show what the server keeps, not what we asked for.
          for (const key of Object.keys(value)) delete local[key];
          if (!sender.busy) local = {};
        }
        redraw();
      },
      {merge: (older, newer) => ({...older, ...newer})});

  function readOnlyReason() {
    const session = ctx.session;
    if (session && session.canWrite === false)
      return session.readOnlyReason || 'this session may not change parameters';
    return null;
  }

  /** A change of the overlay's parameters (merge patch of /overlay), sent now or coalesced. */
  function change(patch, final) {
    const reason = readOnlyReason();
    if (reason) {
      setText(message, `Read-only: ${reason}`);
      return;
    }
    Object.assign(local, patch);
    if (final)
      sender.finish(patch);
    else
      sender.set(patch);
    redraw();
  }

  function overlayParams() {
    const fromParams = ctx.params?.overlay;
    const base = fromParams && typeof fromParams === 'object' ? fromParams : (ctx.status?.overlay ?? {});
    return {
      minMm: local.min_distance_mm ?? base.min_distance_mm,
      maxMm: local.max_distance_mm ?? base.max_distance_mm,
      alpha: local.alpha ?? base.alpha,
      colormap: base.colormap,
    };
  }

  let alphaDragging = false;
  alpha.addEventListener('pointerdown', () => (alphaDragging = true));
  alpha.addEventListener('input', () => change({alpha: Number(alpha.value)}, false));
  alpha.addEventListener('change', () => {
    alphaDragging = false;
    change({alpha: Number(alpha.value)}, true);
  });

  // ---- keys ----
  const stepRangeKey = (which, direction) => () => {
    const patch = stepRange(overlayParams(), which, direction);
    if (patch) change(patch, true);
  };
  const unregister = [
    ctx.keys.register('[', 'Overlay opacity −0.1', () => change({alpha: stepAlpha(overlayParams().alpha, -1)}, true)),
    ctx.keys.register(']', 'Overlay opacity +0.1', () => change({alpha: stepAlpha(overlayParams().alpha, +1)}, true)),
    ctx.keys.register('-', 'Far end of the colour scale −10 %', stepRangeKey('max', -1)),
    ctx.keys.register('=', 'Far end of the colour scale +10 %', stepRangeKey('max', +1)),
    ctx.keys.register('_', 'Near end of the colour scale −10 % (shift + -)', stepRangeKey('min', -1)),
    ctx.keys.register('+', 'Near end of the colour scale +10 % (shift + =)', stepRangeKey('min', +1)),
  ];

  // ---- snapshot ----
  snapshot.addEventListener('click', () => takeSnapshot());
  async function takeSnapshot() {
    snapshot.disabled = true;
    setText(message, 'Snapshot: fetching…');
    const saved = [];
    const failed = [];
    for (const {kind, path} of SNAPSHOTS) {
      try {
        const response = await fetch(new URL(path, document.baseURI), {cache: 'no-store'});
        if (!response.ok) {
          let why = `HTTP ${response.status}`;
          try {
            why += `: ${(await response.json()).error.message}`;
          } catch {
            // No error document: the status says enough.
          }
          failed.push(`${kind} (${why})`);
          continue;
        }
        const blob = await response.blob();
        ctx.meter?.add('api', blob.size);
        const name = snapshotFileName(kind, response.headers.get('X-Frame-Sequence'),
                                      video.lastFrame?.info.sequence);
        download(blob, name);
        saved.push(name);
      } catch (error) {
        failed.push(`${kind} (server not reachable)`);
      }
    }
    snapshot.disabled = false;
    const text = failed.length ? `Snapshot: saved ${saved.join(', ') || 'nothing'}; failed ${failed.join(', ')}` :
                                 `Snapshot: saved ${saved.join(', ')}`;
    setText(message, text);
    snapshot.dataset.saved = saved.join(' ');
    if (failed.length) ctx.notify?.(text, 'error');
  }

  // ---- alarm sound (off by default, kept per browser) ----
  let audio = null;
  let lastBeepMs = -Infinity;
  sound.checked = readStorage(SOUND_KEY) === 'on';
  sound.addEventListener('change', () => {
    writeStorage(SOUND_KEY, sound.checked ? 'on' : 'off');
    // Browsers allow an AudioContext to start only from a gesture: this click is one.
    if (sound.checked) ensureAudio();
  });
  function ensureAudio() {
    if (audio || typeof AudioContext === 'undefined') return audio;
    try {
      audio = new AudioContext();
    } catch {
      audio = null;
    }
    return audio;
  }
  function beep(now) {
    if (!sound.checked || now - lastBeepMs < BEEP_PERIOD_MS) return;
    const context = ensureAudio();
    if (!context) return;
    lastBeepMs = now;
    if (context.state === 'suspended') context.resume().catch(() => {});
    const oscillator = context.createOscillator();
    const gain = context.createGain();
    oscillator.frequency.value = 880;
    gain.gain.setValueAtTime(0.2, context.currentTime);
    gain.gain.exponentialRampToValueAtTime(0.001, context.currentTime + 0.25);
    oscillator.connect(gain).connect(context.destination);
    oscillator.start();
    oscillator.stop(context.currentTime + 0.25);
  }

  // ---- the marker follows the picture's box ----
  let stageBox = {width: 0, height: 0};
  const resizeObserver = typeof ResizeObserver === 'undefined' ? null : new ResizeObserver(([entry]) => {
    stageBox = {width: entry.contentRect.width, height: entry.contentRect.height};
    redraw();
  });
  resizeObserver?.observe(video.stage);

  let announced = {key: '', mm: NaN, atMs: -Infinity, alarm: false};

  function redraw() {
    if (drawing || !ready) return;
    drawing = true;
    try {
      draw();
    } finally {
      drawing = false;
    }
  }

  function draw() {
    const now = performance.now();
    const frame = video.lastFrame;
    const verdict = video.verdict;
    const bitmap = frame ? {width: frame.bitmapWidth, height: frame.bitmapHeight} : null;
    const telemetryFrame = frame?.info.sequence != null ? ctx.frameBySequence?.(frame.info.sequence) : null;
    const {mm, pixel, sequence: seq} = frameDistance(frame?.info ?? null, telemetryFrame ?? null, bitmap);
    const shown = readoutView({mm, sequence: seq, verdict});
    setText(number, shown.number);
    setText(unit, shown.unit);
    setText(sequence, shown.sequence);
    setText(readable, shown.hasNumber ? formatReadable(mm) : '');
    setText(stateLine, shown.state);
    setClass(readout, 'untrusted', !shown.current);
    setClass(readout, 'no-number', !shown.hasNumber);
    setAttr(readout, 'data-verdict', verdict.kind);
    readout.dataset.sequence = seq ?? '';

    const params = overlayParams();
    const map = selectColormap(ctx.colormaps ?? null, params.colormap);
    const t = scalePosition(mm, params.minMm, params.maxMm);
    const colour = shown.current && Number.isFinite(t) ? cssColour(colourAt(map.stops, t)) : 'transparent';
    // Compared with our own last value: the style property reads back in another notation.
    if (swatch.dataset.colour !== colour) {
      swatch.dataset.colour = colour;
      swatch.style.backgroundColor = colour;
    }
    legend.update({minMm: params.minMm, maxMm: params.maxMm, alpha: params.alpha, map});
    legend.setMarker(mm, shown.current);

    // The marker: only on a current picture, where that frame's nearest point is.
    const rect = containRect(stageBox.width, stageBox.height, bitmap?.width ?? 0, bitmap?.height ?? 0);
    const at = shown.current ? markerPosition(pixel, bitmap?.width, bitmap?.height, rect) : null;
    marker.hidden = at === null;
    if (at) {
      const transform = `translate(${at.x.toFixed(1)}px, ${at.y.toFixed(1)}px)`;
      if (marker.style.transform !== transform) marker.style.transform = transform;
      marker.dataset.u = String(pixel.u);
      marker.dataset.v = String(pixel.v);
    }

    // The alarm.
    const threshold = ctx.params?.nearest_surface?.alarm_distance_mm;
    const alarm = alarmView({mm, current: shown.current, thresholdMm: threshold});
    setText(alarmLine, alarm.text);
    setClass(root, 'alarm', alarm.alarm);
    setClass(alarmLine, 'alarming', alarm.alarm);
    alarmBanner.hidden = !alarm.alarm;
    setText(alarmBanner, alarm.alarm ? alarm.text : '');
    if (alarm.alarm) beep(now);
    if (alarm.alarm !== announced.alarm) {
      announced.alarm = alarm.alarm;
      setText(alarmAnnounce, alarm.alarm ? alarm.text : '');
    }

    // Controls: the values shown are the server's (or ours on the way); read-only says why.
    const reason = readOnlyReason();
    readOnly.hidden = reason === null;
    setText(readOnly, reason ? `read-only: ${reason}` : '');
    alpha.disabled = reason !== null;
    if (reason)
      setAttr(alpha, 'aria-describedby', 'overlay-readonly');
    else
      alpha.removeAttribute('aria-describedby');
    legend.setHandlesDisabled(reason);
    if (!alphaDragging && Number.isFinite(params.alpha) && Number(alpha.value) !== params.alpha)
      alpha.value = String(params.alpha);
    setText(alphaValue, Number.isFinite(params.alpha) ? params.alpha.toFixed(2) : '—');

    // Screen readers: state changes at once, distance changes at a calm pace.
    const key = `${shown.current}|${shown.hasNumber}`;
    const moved = shown.hasNumber && !(Math.abs(mm - announced.mm) < ANNOUNCE_CHANGE_MM);
    if (key !== announced.key || (moved && now - announced.atMs > ANNOUNCE_PERIOD_MS)) {
      announced = {...announced, key, mm: shown.hasNumber ? mm : NaN, atMs: now};
      setText(announce, !shown.current ?
          `Distance not current${shown.hasNumber ? `, last ${formatMm(mm)}` : ''}.` :
          shown.hasNumber ? `Nearest surface ${formatMm(mm)}.` : 'No distance reading.');
    }
  }

  const off = [
    ctx.on('params', () => {
      // Our change is confirmed (or overtaken) once a document arrives with nothing in flight.
      if (!sender.busy) local = {};
      redraw();
    }),
    ctx.on('session', redraw),
  ];
  ready = true;
  redraw();

  return {
    dispose() {
      for (const fn of off) fn();
      for (const fn of unregister) fn();
      resizeObserver?.disconnect();
      audio?.close?.();
      video.dispose();
      side.remove();
    },
    resized() {
      redraw();
    },
  };
}

function download(blob, name) {
  const url = URL.createObjectURL(blob);
  const link = document.createElement('a');
  link.href = url;
  link.download = name;
  link.hidden = true;
  document.body.append(link);
  link.click();
  link.remove();
  // The download has its own copy once started; give it a moment before letting go.
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

function readStorage(key) {
  try {
    return globalThis.localStorage?.getItem(key) ?? null;
  } catch {
    return null;
  }
}

function writeStorage(key, value) {
  try {
    globalThis.localStorage?.setItem(key, value);
  } catch {
    // Storage refused (private mode): the toggle still works for this page.
  }
}
