// The sign-in panel and the top bar's access line: the panel opens while reads answer 401 (or
// when Sign in is pressed on an open server), posts the token through ctx.signIn, counts down a
// 429's wait, and clears the field after a success. The token is never stored.

import {Access, accessSummary, signInNotice, tokenFromInput} from '../access.js';
import {byId, setAttr, setClass, setText} from '../dom.js';

export function mountSignIn(ctx) {
  const ui = {
    panel: byId('signin'),
    form: byId('signin-form'),
    token: byId('signin-token'),
    submit: byId('signin-submit'),
    cancel: byId('signin-cancel'),
    notice: byId('signin-notice'),
    accessText: byId('access-text'),
    accessAction: byId('access-action'),
  };
  let loginResult = null;
  let signingIn = false;
  let wanted = false;  // Sign in pressed although reads are open
  let panelShown = false;

  ui.form.addEventListener('submit', async (event) => {
    event.preventDefault();
    if (signingIn || !signInNotice(loginResult, performance.now()).canSubmit) return;
    const input = tokenFromInput(ui.token.value);
    if (input.error) {
      loginResult = {ok: false, kind: 'input', message: input.error};
      ui.token.focus();
      draw();
      return;
    }
    signingIn = true;
    draw();
    try {
      loginResult = await ctx.signIn(input.token);
    } finally {
      signingIn = false;
    }
    if (!loginResult.ok) {
      ui.token.select();
    } else {
      ui.token.value = '';
      wanted = false;
    }
    draw();
  });
  ui.cancel.addEventListener('click', () => {
    wanted = false;
    draw();
  });
  ui.accessAction.addEventListener('click', () => {
    if (accessSummary(ctx.access.state, ctx.access.role).action === 'signout') {
      loginResult = null;
      ctx.signOut();
    } else {
      wanted = true;
    }
    draw();
  });

  function draw() {
    const {state, role} = ctx.access;
    const summary = accessSummary(state, ctx.session?.role ?? role);
    setText(ui.accessText, summary.text);
    ui.accessAction.hidden = summary.action === null;
    setText(ui.accessAction, summary.action === 'signout' ? 'Sign out' : 'Sign in');
    if (state !== Access.OPEN) wanted = false;
    const show = state === Access.NEEDED || wanted;
    ui.panel.hidden = !show;
    setClass(document.body, 'signing-in', show);
    ui.cancel.hidden = state === Access.NEEDED;
    if (show && !panelShown) ui.token.focus();
    panelShown = show;
    const notice = signInNotice(loginResult, performance.now());
    setText(ui.notice, signingIn ? 'Signing in…' : notice.text);
    setAttr(ui.notice, 'data-level', notice.level);
    ui.submit.disabled = signingIn || !notice.canSubmit;
  }

  const offs = [ctx.on('access', draw), ctx.on('session', draw), ctx.on('tick', draw)];
  draw();
  return () => offs.forEach((off) => off());
}
