// The top bar's live parts: the link state, the frame, the bandwidth in use, the thin-link
// switch, why this browser may not change anything, and toasts.

import {byId, setAttr, setText} from '../dom.js';
import {formatRate} from '../lib/meter.js';

const LINK_TEXT = {
  waiting: 'connecting',
  signin: 'sign in',
  lost: 'offline',
  nosignal: 'no signal',
  stale: 'stale',
  warning: 'live',
  ok: 'live',
};
const TOAST_MS = 6000;

export function mountTopbar(ctx) {
  const ui = {
    link: byId('link'),
    linkText: byId('link-text'),
    frame: byId('frame'),
    bandwidth: byId('bandwidth'),
    thin: byId('thin-link'),
    readOnly: byId('read-only'),
    toast: byId('toast'),
  };
  let toastTimer = null;
  let lastBandwidthMs = -Infinity;

  ui.thin.checked = ctx.link.thin;
  ui.thin.addEventListener('change', () => ctx.setThin(ui.thin.checked));

  const offs = [
    ctx.on('safety', (safety) => {
      setText(ui.linkText, LINK_TEXT[safety.level] ?? safety.level);
      setAttr(ui.link, 'data-level', safety.level);
    }),
    ctx.on('status', (status) => {
      const frame = status?.frame ?? {};
      setText(ui.frame,
              Number.isFinite(frame.width) ?
                  `${frame.width}×${frame.height} #${frame.sequence ?? '?'}` :
                  '—');
    }),
    ctx.on('tick', (now) => {
      if (now - lastBandwidthMs < 500) return;
      lastBandwidthMs = now;
      setText(ui.bandwidth, formatRate(ctx.meter.rates().total));
    }),
    ctx.on('link', (link) => {
      ui.thin.checked = link.thin;
      document.body.dataset.thin = String(link.thin);
    }),
    ctx.on('session', (session) => {
      ui.readOnly.hidden = !session.readOnlyReason || session.canWrite;
      setText(ui.readOnly, session.readOnlyReason ?? '');
    }),
    ctx.on('notify', ({text, level}) => {
      setText(ui.toast, text);
      setAttr(ui.toast, 'data-level', level);
      ui.toast.classList.add('visible');
      clearTimeout(toastTimer);
      toastTimer = setTimeout(() => ui.toast.classList.remove('visible'), TOAST_MS);
    }),
  ];
  document.body.dataset.thin = String(ctx.link.thin);
  return () => offs.forEach((off) => off());
}
