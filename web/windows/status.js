// The status window: the pipeline's and the link's figures (fps, latency, drops, valid pixels,
// ages, stage failures, source, matcher, the session, bandwidth), redrawn at most 4 times a
// second; a figure of a status that is not current reads as such.

import {setAttr, setClass, setText} from '../dom.js';
import {describeFailure} from '../lib/api.js';
import {statusFigures} from '../lib/figures.js';
import {recordingView} from '../lib/recording.js';

export const WINDOW = {id: 'status', title: 'Status'};
const REDRAW_MS = 250;
const RECORDING_URL = 'api/v1/recording';
const RECORDING_POLL_MS = {normal: 1000, thin: 5000};

export function mountWindow(root, ctx) {
  root.classList.add('status-window');
  const list = document.createElement('dl');
  list.className = 'status-figures';
  // Recording the dive (pilot): the state polled from the server, a button to start or stop.
  const recorder = document.createElement('div');
  recorder.className = 'status-recording';
  recorder.dataset.figure = 'recording';
  const recorderLabel = document.createElement('span');
  recorderLabel.className = 'status-recording-label';
  recorderLabel.textContent = 'recording';
  const recorderValue = document.createElement('strong');
  const recorderDetail = document.createElement('span');
  recorderDetail.className = 'status-detail';
  const recorderButton = document.createElement('button');
  recorderButton.type = 'button';
  recorderButton.name = 'recording';
  recorder.append(recorderLabel, recorderValue, recorderButton, recorderDetail);
  root.append(recorder, list);
  const cells = new Map();  // key → {row, label, value, detail}
  let lastMs = -Infinity;
  let recordingState = null;
  let recordingBusy = false;
  let lastPollMs = -Infinity;

  function drawRecording() {
    const view = recordingView(recordingState, ctx.session);
    setText(recorderValue, view.value);
    setText(recorderDetail, view.detail);
    setText(recorderButton, view.button);
    recorderButton.disabled = view.disabled || recordingBusy;
    recorderButton.title = view.reason;
    recorderButton.dataset.action = view.action;
    setClass(recorder, 'recording', view.recording);
    setClass(recorder, 'bad', view.bad);
  }

  async function pollRecording() {
    const answer = await ctx.api?.request('GET', RECORDING_URL, null);
    if (answer?.ok) recordingState = answer.body;
    drawRecording();
  }

  recorderButton.addEventListener('click', async () => {
    const action = recorderButton.dataset.action;
    recordingBusy = true;
    drawRecording();
    const answer = await ctx.api.request('POST', RECORDING_URL, {action});
    recordingBusy = false;
    if (!answer.ok) ctx.notify(`Recording: ${describeFailure(answer)}`, 'error');
    else ctx.notify(action === 'start' ? `Recording to ${answer.body.folder}` :
                                         `Recorded ${answer.body.frames} frames to ${answer.body.folder}`);
    await pollRecording();
  });

  function draw() {
    const figures = statusFigures({
      status: ctx.status,
      sinceStatusMs: ctx.safety?.sinceStatusMs ?? 0,
      session: ctx.session,
      rates: ctx.meter.rates(),
      telemetryState: ctx.telemetryState,
      thin: ctx.link.thin,
    });
    for (const figure of figures) {
      let cell = cells.get(figure.key);
      if (!cell) {
        const row = document.createElement('div');
        row.dataset.figure = figure.key;
        const label = document.createElement('dt');
        const value = document.createElement('dd');
        const detail = document.createElement('dd');
        detail.className = 'status-detail';
        row.append(label, value, detail);
        list.append(row);
        cell = {row, label, value, detail};
        cells.set(figure.key, cell);
      }
      setText(cell.label, figure.label);
      setText(cell.value, figure.value);
      setText(cell.detail, figure.detail ?? '');
      cell.detail.hidden = !figure.detail;
      setClass(cell.row, 'bad', figure.bad === true);
    }
    setAttr(root, 'data-trusted', String(ctx.safety?.trusted === true));
  }

  const offs = [
    ctx.on('tick', (now) => {
      if (now - lastPollMs >= RECORDING_POLL_MS[ctx.link.thin ? 'thin' : 'normal']) {
        lastPollMs = now;
        pollRecording();
      }
      if (now - lastMs < REDRAW_MS) return;
      lastMs = now;
      draw();
    }),
    ctx.on('status', draw),
    ctx.on('session', () => {
      draw();
      drawRecording();
    }),
  ];
  draw();
  drawRecording();
  return {
    dispose() {
      offs.forEach((off) => off());
      root.replaceChildren();
    },
    resized() {},
  };
}
