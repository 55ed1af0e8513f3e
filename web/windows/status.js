// The status window: the pipeline's and the link's figures (fps, latency, drops, valid pixels,
// ages, stage failures, source, matcher, the session, bandwidth), redrawn at most 4 times a
// second; a figure of a status that is not current reads as such.

import {setAttr, setClass, setText} from '../dom.js';
import {statusFigures} from '../lib/figures.js';

export const WINDOW = {id: 'status', title: 'Status'};
const REDRAW_MS = 250;

export function mountWindow(root, ctx) {
  root.classList.add('status-window');
  const list = document.createElement('dl');
  list.className = 'status-figures';
  root.append(list);
  const cells = new Map();  // key → {row, label, value, detail}
  let lastMs = -Infinity;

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
      if (now - lastMs < REDRAW_MS) return;
      lastMs = now;
      draw();
    }),
    ctx.on('status', draw),
    ctx.on('session', draw),
  ];
  draw();
  return {
    dispose() {
      offs.forEach((off) => off());
      root.replaceChildren();
    },
    resized() {},
  };
}
