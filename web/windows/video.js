// A video window: one MJPEG stream (web/lib/mjpeg.js) drawn on a canvas, with a caption, the
// frame rate, and what the picture is worth said over it (SIGN IN, WAITING, LOST, FROZEN by
// the local arrival time of the frame on screen, or the safety banner). The overlay window
// (overlay.js) builds on it; left, right and distance are this window on another stream.

import {make, setAttr, setClass, setText} from '../dom.js';
import {MjpegReader, ReaderState, STALL_MS, streamUrl} from '../lib/mjpeg.js';
import {RateCounter} from '../lib/rate_counter.js';
import {videoVerdict} from '../stream.js';

/** The stereo limit the page follows: the parameter, else the status's, else 1 s. */
export function stereoLimitMs(ctx) {
  const fromParams = ctx.params?.staleness?.stereo_limit_ms;
  if (Number.isFinite(fromParams)) return fromParams;
  const fromStatus = ctx.status?.fresh?.stereo_limit_ms;
  return Number.isFinite(fromStatus) ? fromStatus : 1000;
}

/** ctx.on for an event another context may not have (beyond the contract): no-op then. */
export function onIfKnown(ctx, event, fn) {
  try {
    return ctx.on(event, fn);
  } catch {
    return () => {};
  }
}

/**
 * Builds the video view inside `root` and starts reading `path`.
 * @param {HTMLElement} root
 * @param {object} ctx  web/lib/context.js
 * @param {object} o
 * @param {string} o.path  e.g. 'stream/left.mjpg'
 * @param {string} o.caption  what the picture is: the canvas's accessible name
 * @param {string} [o.label]  the caption shown in the toolbar (default: caption)
 * @param {object} [o.ids]  element ids (the overlay keeps the pilot page's), by role
 * @param {(frame) => void} [o.onFrame]  after each frame drawn (mjpeg.js onFrame payload)
 * @param {() => void} [o.onRedraw]  after each redraw (10 Hz and on every frame)
 */
export function createVideoView(root, ctx, {path, caption, label = caption, ids = {}, onFrame = () => {}, onRedraw = () => {}}) {
  const withId = (element, role) => {
    if (ids[role]) element.id = ids[role];
    return element;
  };
  const view = withId(make('section', 'vw'), 'view');
  setAttr(view, 'aria-label', caption);
  const toolbar = make('div', 'vw-toolbar');
  const title = make('span', 'vw-caption', label);
  const fps = make('span', 'vw-fps', '— fps');
  setAttr(fps, 'title', 'frames drawn per second in this window');
  const thinBadge = make('span', 'vw-thin', 'thin link');
  thinBadge.hidden = true;
  const tools = make('div', 'vw-tools');
  toolbar.append(title, fps, thinBadge, tools);

  const stage = withId(make('div', 'vw-stage'), 'stage');
  const canvas = withId(make('canvas', 'vw-canvas'), 'canvas');
  canvas.width = 1280;
  canvas.height = 960;
  setAttr(canvas, 'role', 'img');
  setAttr(canvas, 'aria-label', caption);
  const state = withId(make('div', 'video-state'), 'state');
  const stateTitle = withId(make('span', 'video-state-title', 'WAITING FOR VIDEO'), 'stateTitle');
  const stateDetail = withId(make('span', 'video-state-detail'), 'stateDetail');
  state.append(stateTitle, stateDetail);
  // A box of the image's own shape, as large as fits: the canvas fills it, and whatever marks a
  // pixel (overlay.js) is placed in it in percent.
  const frameBox = make('div', 'vw-frame');
  frameBox.append(canvas);
  stage.append(frameBox, state);
  const body = make('div', 'vw-body');
  body.append(stage);
  view.append(toolbar, body);
  root.append(view);

  const rate = new RateCounter(2000);
  let lastFrame = null;  // the mjpeg.js onFrame payload of the frame on screen
  let everDrawn = false;
  let readerState = ReaderState.CONNECTING;
  let readerDetail = 'connecting…';
  let verdict = videoVerdict({readerState, readerDetail, everDrawn, frameAgeMs: NaN,
                              stereoLimitMs: stereoLimitMs(ctx), safety: ctx.safety});
  let disposed = false;
  let roleAtRefusal = null;  // the session's role when the stream answered 401

  const reader = new MjpegReader(canvas, {
    url: streamUrl(path, {thin: ctx.link?.thin === true}),
    // The server sends a part only when there is a new frame: a silence up to twice the stereo
    // limit is a slow source (shown as VIDEO FROZEN meanwhile), longer a stalled connection.
    stallMs: () => Math.max(STALL_MS, 2 * stereoLimitMs(ctx)),
    onBytes: (n) => ctx.meter?.add('video', n),
    onState: (next, detail) => {
      if (next === ReaderState.SIGN_IN) roleAtRefusal = ctx.session?.role ?? null;
      readerState = next;
      readerDetail = detail;
      redraw();
    },
    onFrame: (frame) => {
      if (lastFrame?.bitmapWidth !== frame.bitmapWidth || lastFrame?.bitmapHeight !== frame.bitmapHeight)
        frameBox.style.setProperty('--aspect', String(frame.bitmapWidth / frame.bitmapHeight));
      lastFrame = frame;
      rate.add(frame.arrivedMs);
      if (!everDrawn) {
        everDrawn = true;
        // performance.now() counts from the navigation: the page's load-to-first-frame time.
        canvas.dataset.firstFrameMs = frame.drawnMs.toFixed(0);
      }
      exposeFrame(canvas, frame);
      onFrame(frame);
      redraw();
    },
  });

  function redraw() {
    if (disposed) return;
    const now = performance.now();
    verdict = videoVerdict({
      readerState,
      readerDetail,
      everDrawn,
      frameAgeMs: lastFrame ? now - lastFrame.arrivedMs : NaN,
      stereoLimitMs: stereoLimitMs(ctx),
      safety: ctx.safety,
    });
    setText(stateTitle, verdict.title);
    setText(stateDetail, verdict.detail);
    setClass(state, 'visible', verdict.kind !== 'live');
    setClass(state, 'corner', verdict.corner);
    setAttr(view, 'data-verdict', verdict.kind);
    setAttr(view, 'data-stream', readerState);
    // Grey whenever the picture is not the current, trusted one.
    setClass(stage, 'untrusted', verdict.kind !== 'live');
    const shownRate = rate.rate(now);
    setText(fps, everDrawn ? `${shownRate.toFixed(1)} fps` : '— fps');
    thinBadge.hidden = ctx.link?.thin !== true;
    onRedraw();
  }

  const off = [
    ctx.on('tick', redraw),
    ctx.on('safety', redraw),
    ctx.on('link', (link) => {
      reader.restart(streamUrl(path, {thin: link?.thin === true}));
      redraw();
    }),
    // Another role than the one refused: a stream refused with 401 is worth asking again (the
    // same role is not: a refusal is not retried).
    ctx.on('session', (session) => {
      if (readerState === ReaderState.SIGN_IN && (session?.role ?? null) !== roleAtRefusal)
        reader.restart();
    }),
    // The credentials changed (signed in or out), or the server is back after a loss (the
    // shell's event, beyond the contract): the old connection belongs to the old cookie or
    // server, and a reconnection need not wait for its back-off.
    onIfKnown(ctx, 'connection', (info) => {
      if (info?.credentials || readerState === ReaderState.RECONNECTING) reader.restart();
    }),
  ];
  reader.start();
  redraw();

  return {
    view,
    toolbar,
    tools,
    body,
    stage,
    frame: frameBox,
    canvas,
    reader,
    get lastFrame() {
      return lastFrame;
    },
    get verdict() {
      return verdict;
    },
    redraw,
    dispose() {
      disposed = true;
      for (const unsubscribe of off) unsubscribe();
      reader.stop('window closed');
      view.remove();
    },
  };
}

/** The frame on screen, for tests and scripts: its part headers as data-* on the canvas. */
function exposeFrame(canvas, frame) {
  const {info} = frame;
  const data = canvas.dataset;
  data.sequence = info.sequence ?? '';
  data.nearestMm = info.nearestMm ?? '';
  data.nearestPixel = info.nearestPixel ? `${info.nearestPixel.u},${info.nearestPixel.v}` : '';
  data.frameSize = info.frameSize ? `${info.frameSize.width}x${info.frameSize.height}` : '';
  data.armOffsetMs = info.armOffsetMs ?? '';
  data.timestamp = info.timestampS ?? '';
  data.imageSize = `${frame.bitmapWidth}x${frame.bitmapHeight}`;
  data.bytes = String(frame.bytes);
  data.framesDrawn = String(Number(data.framesDrawn ?? 0) + 1);
}

/**
 * The plain video window (left, right, distance) as a window module's mountWindow.
 * @returns {(root, ctx) => {dispose, resized}}
 */
export function videoWindow({path, caption}) {
  return function mountWindow(root, ctx) {
    root.classList.add('video-window');
    const view = createVideoView(root, ctx, {path, caption});
    return {
      dispose: () => view.dispose(),
      resized: () => {},
    };
  };
}
