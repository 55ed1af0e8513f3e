// ctx: what every window gets (see /work/prompts/contract10.md, "ctx"). One status poller, one
// safety verdict, one telemetry socket, one parameter document, one session, one byte meter,
// one key registry for the whole page, so windows opened and closed at any time share them
// instead of each polling the server.

import {Access, accessFromAnswers, loginOutcome, SESSION_URL} from '../access.js';
import {COLORMAP_URL, parseColormapFile} from '../colormap.js';
import {Level, StatusWatch} from '../safety.js';
import {StatusPoller} from '../status.js';

import {Api} from './api.js';
import {KeyRegistry} from './keys.js';
import {Meter} from './meter.js';
import {accessFromSession, sameSession, SESSION_PATH, sessionFromAccess, sessionFromRoute, UNKNOWN_SESSION} from './session.js';
import {FrameHistory, RATE_HZ, socketUrl, TELEMETRY_PATH, TelemetryClient} from './telemetry.js';

export const EVENTS = Object.freeze([
  'status', 'safety', 'frame', 'params', 'session', 'link', 'tick',
  // Beyond the contract, for the shell: sign-in state, toasts, a connection regained.
  'access', 'notify', 'connection', 'telemetry-state',
]);
export const TICK_MS = 100;
export const LINK_STORAGE_KEY = 'rovdepth.link';
const STATUS_PATH = 'api/v1/status';
const PARAMS_PATH = 'api/v1/params';
const COLORMAP_RETRY_MS = 2000;

/** Whether the link starts thin: ?thin=1 / ?thin=0 wins over what this browser kept. Pure. */
export function initialThin(search, stored) {
  const asked = new URLSearchParams(search).get('thin');
  if (asked === '1' || asked === 'true') return true;
  if (asked === '0' || asked === 'false') return false;
  return stored === 'thin';
}

/** The 'safety' payload of a safety.js verdict. Pure. */
export function safetyOf(verdict) {
  const first = verdict.banners[0];
  return {
    trusted: verdict.trusted,
    level: verdict.level,
    title: first ? first.title : 'LIVE',
    detail: first ? first.detail : 'stereo frame and arm pose are current',
    banners: verdict.banners,
    sinceStatusMs: verdict.sinceStatusMs,
  };
}

/**
 * @param {object} [o]
 * @param {Location|URL} [o.location]
 * @param {Storage} [o.storage]  localStorage (the link choice)
 */
export function createContext({location = globalThis.location, storage = safeStorage()} = {}) {
  const listeners = new Map(EVENTS.map((name) => [name, new Set()]));
  const meter = new Meter();
  const keys = new KeyRegistry();
  const frames = new FrameHistory();
  const watch = new StatusWatch();
  const timers = [];

  const ctx = {
    status: null,
    safety: null,
    frame: null,
    params: null,
    session: UNKNOWN_SESSION,
    link: {thin: initialThin(location.search, storage?.getItem(LINK_STORAGE_KEY))},
    colormaps: null,
    /** The telemetry socket: 'connecting' | 'open' | 'closed'. */
    telemetryState: 'closed',
    /** {state: access.js Access, role}: how the page is let in (the shell's sign-in uses it). */
    access: {state: Access.UNKNOWN, role: null},
    meter,
    keys: {
      register: (key, description, fn) => keys.register(key, description, fn),
      list: () => keys.list(),
      dispatch: (event) => keys.dispatch(event),
    },
    api: null,

    on(event, fn) {
      const set = listeners.get(event);
      if (!set)
        throw new Error(`ctx.on: unknown event "${event}"; expected one of ${EVENTS.join(', ')}`);
      set.add(fn);
      return () => set.delete(fn);
    },
    frameBySequence: (sequence) => frames.get(sequence),
    notify(text, level = 'info') {
      emit('notify', {text: String(text), level});
    },
    /** After an accepted change of the parameters: fetch them again and tell the windows. */
    paramsChanged: () => fetchParams(),
    setThin(thin) {
      thin = thin === true;
      if (thin === ctx.link.thin) return;
      ctx.link = {thin};
      try {
        storage?.setItem(LINK_STORAGE_KEY, thin ? 'thin' : 'full');
      } catch {
        // Storage refused (private mode, quota): the switch still works for this page.
      }
      telemetry.setRate(thin ? RATE_HZ.thin : RATE_HZ.normal);
      emit('link', ctx.link);
    },
    signIn,
    signOut,
    start,
    stop,
  };

  function emit(event, payload) {
    for (const fn of [...listeners.get(event)]) {
      try {
        fn(payload);
      } catch (error) {
        // One window's bug must not keep the others (or the safety banner) from updating.
        console.error(`ctx: a listener of "${event}" failed:`, error);
      }
    }
  }

  ctx.api = new Api({
    meter,
    base: location.href,
    onAnswer: (status) => {
      if (status === 401) needSignIn(null);
    },
  });

  let connectionLost = false;
  const poller = new StatusPoller({
    url: new URL(STATUS_PATH, location.href).href,
    onStatus: (status) => {
      meter.add('api', JSON.stringify(status).length + 200);
      watch.accept(status, performance.now());
      ctx.status = status;
      if (ctx.access.state === Access.UNKNOWN || ctx.access.state === Access.NEEDED) learnAccess();
      if (connectionLost) {
        connectionLost = false;
        regained();
      }
      emit('status', status);
      emitSafety();
    },
    onFailure: (reason) => {
      watch.fail(reason, performance.now());
      connectionLost = true;
      setStatusNull();
      emitSafety();
    },
    onUnauthorized: (message) => {
      needSignIn(message);
      emitSafety();
    },
  });

  function setStatusNull() {
    if (ctx.status === null) return;
    ctx.status = null;
    emit('status', null);
  }

  function emitSafety() {
    const verdict = watch.assess(performance.now());
    // A long silence is a lost connection too, although no request failed yet.
    if (!verdict.trusted && verdict.level === Level.LOST) {
      connectionLost = true;
      setStatusNull();
    }
    ctx.safety = safetyOf(verdict);
    emit('safety', ctx.safety);
  }

  /** The server answers again after a loss: sockets and documents are renewed at once. */
  function regained() {
    if (telemetry.state !== 'open') telemetry.restart();
    fetchParams();
    learnSession();
    emit('connection', {lost: false});
  }

  const telemetry = new TelemetryClient({
    url: socketUrl(TELEMETRY_PATH, location.href),
    meter,
    onState: (state) => {
      ctx.telemetryState = state;
      emit('telemetry-state', state);
    },
    onMessage: (message) => {
      if (message.type === 'frame') {
        frames.add(message);
        ctx.frame = message;
        emit('frame', message);
      } else if (message.type === 'params') {
        fetchParams();
      }
    },
  });
  telemetry.rateHz = ctx.link.thin ? RATE_HZ.thin : RATE_HZ.normal;

  let paramsEpoch = 0;
  async function fetchParams() {
    const epoch = ++paramsEpoch;
    const answer = await ctx.api.request('GET', PARAMS_PATH);
    if (epoch !== paramsEpoch || !answer.ok || !answer.body || typeof answer.body !== 'object')
      return;
    ctx.params = answer.body.params && typeof answer.body.params === 'object' ?
        answer.body.params :
        answer.body;
    emit('params', ctx.params);
  }

  async function loadColormaps() {
    try {
      const response = await fetch(new URL(COLORMAP_URL, location.href), {cache: 'no-cache'});
      if (!response.ok) throw new Error(`HTTP ${response.status}`);
      const text = await response.text();
      meter.add('api', text.length);
      ctx.colormaps = parseColormapFile(JSON.parse(text));
    } catch {
      timers.push(setTimeout(loadColormaps, COLORMAP_RETRY_MS));
    }
  }

  // ---- who we are to the server ----
  let accessEpoch = 0;  // an answer to an older question is dropped
  let sessionRoute = null;  // null unknown, true the server has GET api/v1/session, false not

  function setAccess(state, role) {
    if (ctx.access.state === state && ctx.access.role === role) return;
    const wasLetIn = ctx.access.state === Access.OPEN || ctx.access.state === Access.SIGNED_IN;
    ctx.access = {state, role};
    accessEpoch++;
    emit('access', ctx.access);
    const letIn = state === Access.OPEN || state === Access.SIGNED_IN;
    if (letIn && !wasLetIn) {
      // Now allowed to read: the socket refused before is worth opening, the params fetching.
      telemetry.restart();
      fetchParams();
    }
    if (sessionRoute !== true) setSession(sessionFromAccess(state, role));
  }

  function setSession(session) {
    if (sameSession(session, ctx.session)) return;
    ctx.session = {role: session.role, canWrite: session.canWrite,
                   readOnlyReason: session.readOnlyReason};
    emit('session', ctx.session);
  }

  function needSignIn(message) {
    watch.requireSignIn(message, performance.now());
    setStatusNull();
    setAccess(Access.NEEDED, null);
    if (sessionRoute === true) learnSession();
  }

  /** GET api/v1/session: the role of our cookie. Resolves true when the route answered. */
  async function learnSession() {
    if (sessionRoute === false) return false;
    const epoch = accessEpoch;
    const answer = await ctx.api.request('GET', SESSION_PATH);
    const session = sessionFromRoute(answer.status, answer.body);
    if (session === null) {
      // 404/405: an older server; anything else (no answer): ask again with the next status.
      if (answer.status === 404 || answer.status === 405) sessionRoute = false;
      return false;
    }
    sessionRoute = true;
    if (epoch === accessEpoch || ctx.access.state === Access.UNKNOWN) {
      const next = accessFromSession(session);
      // A 401 of the status is the truth about reads even if the session route is slower.
      if (!(ctx.access.state === Access.NEEDED && next.access === Access.OPEN))
        setAccess(next.access, next.role ?? ctx.access.role);
    }
    setSession(session);
    return true;
  }

  /**
   * Reads work; do they because of our cookie? The session route says; without it, ask for the
   * status once without the cookie (an open server answers that too).
   */
  async function learnAccess() {
    if (await learnSession()) return;
    if (ctx.access.role) {
      setAccess(Access.SIGNED_IN, ctx.access.role);
      return;
    }
    const epoch = accessEpoch;
    let withoutSession = null;
    try {
      const response = await fetch(
          new URL(STATUS_PATH, location.href), {cache: 'no-store', credentials: 'omit'});
      withoutSession = response.status;
    } catch {
      return;  // the poller reports an unreachable server; ask again with the next status
    }
    if (epoch !== accessEpoch) return;
    const next = accessFromAnswers(200, withoutSession, null);
    setAccess(next.access, next.role);
  }

  /** POST the token; resolves with access.js loginOutcome() (or {ok:false, kind:'error'}). */
  async function signIn(token) {
    let outcome;
    try {
      // The token goes in the body only: never in the URL, never stored by the page.
      const response = await fetch(new URL(SESSION_URL, location.href), {
        method: 'POST',
        headers: {'Content-Type': 'application/json'},
        body: JSON.stringify({token}),
        cache: 'no-store',
      });
      let body = null;
      try {
        body = await response.json();
      } catch {
        // No JSON: loginOutcome goes by the status code.
      }
      outcome = loginOutcome(
          response.status, body, response.headers.get('Retry-After'), performance.now());
    } catch {
      outcome = {ok: false, kind: 'error', message: 'server not reachable'};
    }
    if (!outcome.ok) return outcome;
    watch.forget();
    setStatusNull();
    setAccess(Access.SIGNED_IN, outcome.role);
    // Sockets opened before (open reads) belong to the old credentials: open them again.
    telemetry.restart();
    emit('connection', {lost: false, credentials: true});
    poller.pollNow();
    learnSession();
    fetchParams();
    return outcome;
  }

  async function signOut() {
    try {
      await fetch(new URL(SESSION_URL, location.href), {method: 'DELETE', cache: 'no-store'});
    } catch {
      // The server forgets sessions when it stops; the cookie then opens nothing.
    }
    watch.forget();
    setStatusNull();
    setAccess(Access.UNKNOWN, null);
    telemetry.restart();
    emit('connection', {lost: false, credentials: true});
    poller.pollNow();
    learnSession();
  }

  function start() {
    loadColormaps();
    poller.start();
    telemetry.start();
    fetchParams();
    learnSession();
    emitSafety();
    timers.push(setInterval(() => {
      emitSafety();
      emit('tick', performance.now());
    }, TICK_MS));
  }

  function stop() {
    poller.stop();
    telemetry.stop();
    for (const timer of timers) {
      clearInterval(timer);
      clearTimeout(timer);
    }
  }

  return ctx;
}

function safeStorage() {
  try {
    return globalThis.localStorage ?? null;
  } catch {
    return null;  // a sandboxed frame throws on access
  }
}
