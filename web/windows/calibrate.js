// The Calibrate window (issue 11 §4): the rectified left video with the board the server detects
// drawn over it, the coverage of the captured views per camera, and the flow's buttons: capture
// (or automatic capture), the board's size, run with a method and its progress, the residuals per view with a drop
// button each, apply to the running rig, save to the config. The state is polled from
// api/v1/calibration (which keeps the server's detection running while the window is open);
// an observer sees everything, the buttons off, and why.

import {make, setAttr, setClass, setText} from '../dom.js';
import {describeFailure} from '../lib/api.js';
import {boardOutline, calibrationView} from '../lib/calibration.js';
import {createVideoView} from './video.js';

export const WINDOW = {id: 'calibrate', title: 'Calibrate'};
const STATE_URL = 'api/v1/calibration';
const POLL_MS = {normal: 250, thin: 2000};
const SVG = 'http://www.w3.org/2000/svg';

function svg(tag, attributes = {}) {
  const element = document.createElementNS(SVG, tag);
  for (const [name, value] of Object.entries(attributes)) element.setAttribute(name, String(value));
  return element;
}

function button(name, text) {
  const element = make('button', 'calib-button', text);
  element.type = 'button';
  element.name = name;
  return element;
}

export function mountWindow(root, ctx) {
  root.classList.add('calibrate-window');
  const container = make('div', 'calib');
  const readOnly = make('p', 'calib-note calib-readonly');
  readOnly.hidden = true;

  // The video, and over it (in the box of the image's shape) the board in rectified pixels.
  const videoBox = make('div', 'calib-video video-window');
  const video = createVideoView(videoBox, ctx, {
    path: 'stream/left.mjpg', caption: 'Left camera, rectified, with the detected board'});
  const overlay = svg('svg', {class: 'calib-overlay', preserveAspectRatio: 'none', 'aria-hidden': 'true'});
  const outline = svg('polygon', {class: 'calib-outline'});
  const dots = svg('g', {class: 'calib-corners'});
  overlay.append(outline, dots);
  video.frame.append(overlay);

  const detection = make('p', 'calib-detection', 'Looking for the board…');
  setAttr(detection, 'aria-live', 'polite');

  const controls = make('div', 'calib-controls');
  const capture = button('capture', 'Capture view');
  const auto = button('auto', 'Auto capture: off');
  setAttr(auto, 'aria-pressed', 'false');
  const method = make('select', 'calib-method');
  method.name = 'method';
  setAttr(method, 'aria-label', 'Calibration method');
  for (const [value, label] of [['zhang', 'Zhang (OpenCV)'], ['rahman-krouglicof', 'Rahman–Krouglicof']]) {
    const option = make('option', '', label);
    option.value = value;
    method.append(option);
  }
  const run = button('run', 'Run');
  const progress = make('progress', 'calib-progress');
  progress.max = 1;
  progress.value = 0;
  setAttr(progress, 'aria-label', 'Calibration progress');
  const progressText = make('span', 'calib-progress-text');
  controls.append(capture, auto, method, run, progress, progressText);

  // The target: inner corners across and down and the square's size. Setting it starts a new
  // session on the server (the views' corners are of the old board).
  const boardForm = make('form', 'calib-controls calib-board');
  setAttr(boardForm, 'aria-label', 'Calibration board');
  const boardFields = {};
  let boardEdited = false;  // the pilot typed a size not yet set
  for (const [name, label, min, max, step] of [['cols', 'Inner corners across', 3, 200, 1],
                                               ['rows', 'Inner corners down', 3, 200, 1],
                                               ['square_mm', 'Square size [mm]', 0.1, 1000, 'any']]) {
    const input = make('input', 'calib-board-field');
    Object.assign(input, {type: 'number', name, min, max, step, required: true});
    input.addEventListener('input', () => { boardEdited = true; });
    const wrapper = make('label', 'calib-board-label', `${label} `);
    wrapper.append(input);
    boardForm.append(wrapper);
    boardFields[name] = input;
  }
  const setBoard = button('board', 'Set board');
  setBoard.type = 'submit';
  boardForm.append(setBoard);

  const coverage = make('div', 'calib-coverage');
  const grids = {};
  for (const side of ['left', 'right']) {
    const figure = make('figure', 'calib-grid');
    const canvas = make('canvas');
    canvas.width = 160;
    canvas.height = 120;
    canvas.dataset.side = side;
    setAttr(canvas, 'role', 'img');
    setAttr(canvas, 'aria-label', `${side} coverage`);
    const caption = make('figcaption', '', `${side} coverage`);
    figure.append(canvas, caption);
    coverage.append(figure);
    grids[side] = {canvas, caption};
  }

  const table = make('table', 'calib-views');
  const head = make('thead');
  const headRow = make('tr');
  for (const title of ['view', 'rms left', 'rms right', 'in the result', 'drop'])
    headRow.append(make('th', '', title));
  head.append(headRow);
  const body = make('tbody');
  table.append(head, body);

  const finish = make('div', 'calib-controls');
  const apply = button('apply', 'Apply to the running rig');
  const save = button('save', 'Save to the config');
  finish.append(apply, save);
  const outcome = make('p', 'calib-outcome');

  container.append(readOnly, videoBox, detection, boardForm, controls, coverage, table, finish, outcome);
  root.append(container);

  let state = null;
  let busy = false;
  let lastPollMs = -Infinity;
  let drawnViews = '';

  let polling = false;
  async function poll() {
    if (polling) return;  // a slow answer is not asked for twice
    polling = true;
    const answer = await ctx.api?.request('GET', STATE_URL, null);
    polling = false;
    if (answer?.ok) state = answer.body;
    draw();
  }

  async function act(action, payload = {}, done = null) {
    busy = true;
    draw();
    const answer = await ctx.api.request('POST', `${STATE_URL}/${action}`, payload);
    busy = false;
    if (!answer.ok) ctx.notify(`Calibration: ${describeFailure(answer)}`, 'error');
    else if (done) ctx.notify(done(answer.body));
    await poll();
  }

  capture.addEventListener('click', () => act('capture', {}, (view) => `Captured ${view.name}`));
  auto.addEventListener('click', () => act('auto', {on: !(state?.auto?.on === true)}));
  run.addEventListener('click', () => act('run', {method: method.value}));
  apply.addEventListener('click', () => act('apply', {}, (applied) =>
    `Calibration applied from frame ${applied.applies_from_frame}`));
  save.addEventListener('click', () => act('save', {}, (saved) => `Saved to ${saved.file}`));
  boardForm.addEventListener('submit', (event) => {
    event.preventDefault();
    const board = {cols: Number(boardFields.cols.value), rows: Number(boardFields.rows.value),
                   square_mm: Number(boardFields.square_mm.value)};
    boardEdited = false;
    act('board', board, (set) => `Board ${set.cols}×${set.rows} inner corners, ${set.square_mm} mm squares`);
  });
  body.addEventListener('click', (event) => {
    const target = event.target.closest('button[data-view]');
    if (target) act('drop', {view: target.dataset.view}, (dropped) => `Dropped ${dropped.dropped}`);
  });

  function drawDetection(view) {
    const image = state?.image;
    if (image?.width_px > 0) setAttr(overlay, 'viewBox', `0 0 ${image.width_px} ${image.height_px}`);
    const corners = state?.detection?.left?.found ? (state.detection.left_rectified ?? []) : [];
    const key = corners.map((p) => p.join(',')).join(' ');
    if (overlay.dataset.corners !== String(corners.length) || outline.dataset.key !== key) {
      const radius = Math.max(2, (image?.width_px ?? 640) / 200);
      dots.replaceChildren(...corners.map(([u, v]) => svg('circle', {cx: u, cy: v, r: radius})));
      const ring = boardOutline(corners, state?.board);
      setAttr(outline, 'points', ring.map((p) => p.join(',')).join(' '));
      outline.dataset.key = key;
      overlay.dataset.corners = String(corners.length);
    }
    // The detection lags the video by its own time and the poll's: on a newer frame than its own
    // the board is drawn faded, since it may have moved since.
    const onScreen = Number(video.lastFrame?.info.sequence);
    const behind = Number.isFinite(onScreen) && state?.detection ? onScreen - state.detection.sequence : 0;
    setClass(overlay, 'calib-stale', behind > 2);
    overlay.dataset.sequence = String(state?.detection?.sequence ?? '');
    setText(detection, view.detection);
    setClass(detection, 'found', view.seenInBoth);
  }

  function drawGrid(side, cells) {
    const {canvas, caption} = grids[side];
    const g = canvas.getContext('2d');
    g.fillStyle = '#0b1118';
    g.fillRect(0, 0, canvas.width, canvas.height);
    if (!cells) return;
    const w = canvas.width / cells.cols;
    const h = canvas.height / cells.rows;
    for (let j = 0; j < cells.rows; ++j) {
      for (let i = 0; i < cells.cols; ++i) {
        const n = cells.counts[j * cells.cols + i] ?? 0;
        if (n === 0) continue;
        // More views over a cell, brighter (three or more: full).
        g.fillStyle = `rgba(124, 196, 255, ${Math.min(1, 0.3 + 0.23 * n)})`;
        g.fillRect(i * w + 0.5, j * h + 0.5, w - 1, h - 1);
      }
    }
    const text = `${side} coverage ${Math.round(100 * cells.fraction)} %`;
    setText(caption, text);
    setAttr(canvas, 'aria-label', text);
    canvas.dataset.fraction = String(cells.fraction);
  }

  function drawViews(view) {
    const key = JSON.stringify([view.views, view.drop.disabled, view.drop.title]);
    if (key === drawnViews) return;
    drawnViews = key;
    body.replaceChildren(...view.views.map((row) => {
      const tr = make('tr');
      tr.dataset.view = row.name;
      setClass(tr, 'bad', row.bad);
      const drop = button('drop', 'Drop');
      drop.dataset.view = row.name;
      drop.disabled = view.drop.disabled;
      drop.title = view.drop.title;
      setAttr(drop, 'aria-label', `Drop ${row.name}`);
      const cell = make('td');
      cell.append(drop);
      tr.append(make('td', '', row.name), make('td', '', row.left), make('td', '', row.right),
                make('td', '', row.note), cell);
      return tr;
    }));
  }

  function draw() {
    const view = calibrationView(state, ctx.session, {busy});
    readOnly.hidden = view.mayWrite;
    setText(readOnly, view.reason ? `Read-only: ${view.reason}` : '');
    for (const [element, decision] of [[capture, view.capture], [run, view.run], [apply, view.apply],
                                       [save, view.save], [auto, view.auto]]) {
      element.disabled = decision.disabled;
      element.title = decision.title;
    }
    method.disabled = !view.mayWrite || view.running;
    for (const element of [...Object.values(boardFields), setBoard]) {
      element.disabled = !view.mayWrite || view.running || busy;
      element.title = !view.mayWrite ? view.reason : (view.running ? 'A calibration runs.' : '');
    }
    // The server's board, unless the pilot is typing a new one.
    if (state?.board && !boardEdited && !boardForm.contains(document.activeElement)) {
      for (const name of ['cols', 'rows', 'square_mm']) {
        if (boardFields[name].value !== String(state.board[name])) boardFields[name].value = String(state.board[name]);
      }
    }
    setText(auto, view.auto.text);
    setAttr(auto, 'aria-pressed', String(view.auto.on));
    progress.value = view.progressValue;
    setText(progressText, view.progress);
    setAttr(root, 'data-run', state?.run?.state ?? '');
    setText(outcome, [view.applied, view.saved].filter(Boolean).join(' · '));
    drawDetection(view);
    drawGrid('left', view.coverage('left'));
    drawGrid('right', view.coverage('right'));
    drawViews(view);
  }

  const offs = [
    ctx.on('tick', (now) => {
      if (now - lastPollMs < POLL_MS[ctx.link?.thin ? 'thin' : 'normal']) return;
      lastPollMs = now;
      poll();
    }),
    ctx.on('session', draw),
  ];
  draw();
  return {
    dispose() {
      offs.forEach((off) => off());
      video.dispose();
      root.replaceChildren();
    },
    resized() {},
  };
}
