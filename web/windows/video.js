// A video window: one MJPEG stream (web/lib/mjpeg.js) drawn on a canvas, with a caption, the
// frame rate, and what the picture is worth said over it (SIGN IN, WAITING, LOST, FROZEN by
// the local arrival time of the frame on screen, or the safety banner). The overlay window
// (overlay.js) builds on it; left, right and distance are this window on another stream.

import {make, setAttr, setClass, setText} from '../dom.js';
import {MjpegReader, ReaderState, streamUrl} from '../lib/mjpeg.js';
import {RateCounter, videoVerdict} from '../stream.js';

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
 * @param {string} o.caption  what the picture is, for the caption and the canvas's name
 * @param {object} [o.ids]  element ids (the overlay keeps the pilot page's), by role
 * @param {(frame) => void} [o.onFrame]  after each frame drawn (mjpeg.js onFrame payload)
 * @param {() => void} [o.onRedraw]  after each redraw (10 Hz and on every frame)
 */
export function createVideoView(root, ctx, {path, caption, ids = {}, onFrame = () => {}, onRedraw = () => {}}) {
  const withId = (element, role) => {
    if (ids[role]) element.id = ids[role];
    return element;
  };
  const view = withId(make('section', 'vw'), 'view');
  setAttr(view, 'aria-label', caption);
  const toolbar = make('div', 'vw-toolbar');
  const title = make('span', 'vw-caption', caption);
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
  stage.append(canvas, state);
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

  const reader = new MjpegReader(canvas, {
    url: streamUrl(path, {thin: ctx.link?.thin === true}),
    onBytes: (n) => ctx.meter?.add('video', n),
    onState: (next, detail) => {
      readerState = next;
      readerDetail = detail;
      redraw();
    },
    onFrame: (frame) => {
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
    // A role came (signed in) or went: a stream refused with 401 is worth asking again.
    ctx.on('session', () => {
      if (readerState === ReaderState.SIGN_IN || readerState === ReaderState.RECONNECTING)
        reader.restart();
    }),
    // The server is back, or the credentials changed (the shell's event, beyond the contract):
    // the old connection belongs to the old server or cookie.
    onIfKnown(ctx, 'connection', (info) => {
      if (info?.credentials || readerState !== ReaderState.LIVE) reader.restart();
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
