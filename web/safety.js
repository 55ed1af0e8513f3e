// Decides whether the distance on screen can be trusted, and what the pilot must be told when
// it cannot. Pure logic over the status documents and the client's clock (performance.now() in
// the page, any monotonic millisecond clock in tests), so it can be checked without a browser.
//
// The MJPEG <img> cannot tell us reliably when a new frame arrived (browsers differ in whether
// they fire load per part, and naturalWidth does not change), so frame freshness is judged
// from the status document: fresh.stereo / fresh.stereo_age_ms and frame.sequence advancing.

import {formatAge} from './format.js';

/** The status must have been received this recently, else the connection counts as lost. */
export const STATUS_MAX_AGE_MS = 1000;
/**
 * server.uptime_s must advance within this time, else the server is sending a frozen document.
 * Longer than STATUS_MAX_AGE_MS so that an uptime reported in whole seconds still passes.
 */
export const UPTIME_MAX_STILL_MS = 2500;

// Severity, worst first. `trusted` says whether the distance may be shown as current.
export const Level = Object.freeze({
  SIGN_IN: 'signin',      // the server shows nothing without a role: somebody must sign in
  WAITING: 'waiting',     // nothing received yet
  LOST: 'lost',           // no current status from the server
  NO_SIGNAL: 'nosignal',  // the stereo frame behind the numbers is too old or frozen
  STALE: 'stale',         // the arm pose behind the numbers is too old
  WARNING: 'warning',     // numbers current, but something needs the pilot's attention
  OK: 'ok',
});
const RANK = [
  Level.SIGN_IN, Level.WAITING, Level.LOST, Level.NO_SIGNAL, Level.STALE, Level.WARNING, Level.OK
];

/** Tracks the stream of status documents and failures; assess() says what to show now. */
export class StatusWatch {
  constructor() {
    this.forget();
  }

  /** A status document arrived at client time nowMs. */
  accept(status, nowMs) {
    const sequence = status?.frame?.sequence;
    if (sequence !== this.sequence) {
      this.sequence = sequence;
      this.sequenceSinceMs = nowMs;
    }
    const uptime = status?.server?.uptime_s;
    if (uptime !== this.uptimeS) {
      this.uptimeS = uptime;
      this.uptimeSinceMs = nowMs;
    }
    this.status = status;
    this.receivedAtMs = nowMs;
    this.failure = null;
    this.signIn = null;
  }

  /** The status request failed (network error, timeout, HTTP error, bad JSON). */
  fail(reason, nowMs) {
    this.failure = {reason, atMs: nowMs};
    this.signIn = null;
  }

  /**
   * The server refused the status for want of a role (401). What an earlier status said is
   * forgotten: the page must not keep showing numbers that nobody may read any more.
   */
  requireSignIn(reason, nowMs) {
    this.forget();
    this.signIn = {reason, atMs: nowMs};
  }

  /** Back to nothing received (e.g. just signed in or out): waiting for the first status. */
  forget() {
    this.status = null;
    this.receivedAtMs = -Infinity;
    this.failure = null;  // {reason, atMs} of the latest failure after the latest success
    this.signIn = null;   // {reason, atMs}: the server answered 401 after the latest success
    this.sequence = undefined;
    this.sequenceSinceMs = -Infinity;
    this.uptimeS = undefined;
    this.uptimeSinceMs = -Infinity;
  }

  /**
   * What the page must show at client time nowMs:
   * {level, trusted, banners: [{level, title, detail, short}], sinceStatusMs}
   * Banners are ordered worst first; `trusted` is false whenever the distance is not current.
   */
  assess(nowMs) {
    const banners = [];
    // short: the few words shown under the distance readout; detail: the full explanation.
    const add = (level, title, detail, short = detail) =>
        banners.push({level, title, detail, short});
    const sinceStatusMs = nowMs - this.receivedAtMs;

    if (this.signIn) {
      // Not "connection lost": the server is there and answering; it wants a token.
      add(Level.SIGN_IN, 'SIGN IN',
          'to see the distances: this server shows them only to a pilot or an observer',
          'SIGN IN to see the distances');
      return finish(banners, sinceStatusMs);
    }
    if (this.status === null) {
      if (this.failure)
        add(Level.LOST, 'CONNECTION LOST', `${this.failure.reason}; no status yet`,
            'no status yet');
      else
        add(Level.WAITING, 'CONNECTING', 'waiting for the first status from the server',
            'no status yet');
      return finish(banners, sinceStatusMs);
    }
    const noStatusFor = `no status for ${formatAge(sinceStatusMs)}`;
    if (this.failure) {
      add(Level.LOST, 'CONNECTION LOST',
          `${this.failure.reason}; last status ${formatAge(sinceStatusMs)} ago`, noStatusFor);
    } else if (sinceStatusMs > STATUS_MAX_AGE_MS) {
      add(Level.LOST, 'CONNECTION LOST', noStatusFor);
    }
    // Without a current status the last one is history: what it says about stereo, arm and
    // joints would only bury the one thing that matters under consequences of it.
    if (banners.length > 0) return finish(banners, sinceStatusMs);

    const s = this.status;
    if (typeof s.server?.uptime_s === 'number' &&
        nowMs - this.uptimeSinceMs > UPTIME_MAX_STILL_MS) {
      add(Level.LOST, 'STATUS FROZEN',
          `server clock has not advanced for ${formatAge(nowMs - this.uptimeSinceMs)}`,
          'status frozen');
    }

    const fresh = s.fresh;
    if (fresh === null || typeof fresh !== 'object') {
      add(Level.NO_SIGNAL, 'STATUS INCOMPLETE', 'the server does not report how fresh its data is',
          'freshness not reported');
    } else {
      assessStereo(fresh, s.frame, nowMs, sinceStatusMs, this.sequenceSinceMs, add, s.inputs?.stereo);
      assessArm(fresh, add, s.inputs?.joints);
    }

    assessStages(s.stage_failures, add);

    const outside = Array.isArray(s.joints_outside_limits) ? s.joints_outside_limits : [];
    if (outside.length > 0) {
      const names = outside.map((j) => (Number.isInteger(j) ? `J${j + 1}` : String(j)));
      add(Level.WARNING, 'JOINT LIMITS',
          `${names.join(', ')} outside ${
              outside.length > 1 ? 'their' : 'its'} limits — check the arm pose`,
          'joint limits');
    }
    return finish(banners, sinceStatusMs);
  }
}

/** " — name: reason" of an input (status inputs.stereo / inputs.joints) that reports a fault. */
function inputFault(input) {
  return typeof input?.reason === 'string' && input.reason !== '' && input.state !== 'ok' ?
      ` — ${input.name ? `${input.name}: ` : ''}${input.reason}` :
      '';
}

function assessStereo(fresh, frame, nowMs, sinceStatusMs, sequenceSinceMs, addBanner, stereo) {
  // The camera pair's own account, when it has one: which camera was lost, and since when.
  const why = inputFault(stereo);
  const add = (level, title, detail, short) => addBanner(level, title, detail + why, short);
  const limitMs =
      Number.isFinite(fresh.stereo_limit_ms) ? fresh.stereo_limit_ms : STATUS_MAX_AGE_MS;
  // The frame has aged since the server measured it: add the time the status has been here.
  const ageMs =
      Number.isFinite(fresh.stereo_age_ms) ? fresh.stereo_age_ms + Math.max(0, sinceStatusMs) : NaN;
  if (fresh.stereo !== true) {
    add(Level.NO_SIGNAL, 'NO SIGNAL',
        Number.isFinite(ageMs) ? `stereo frame ${formatAge(ageMs)} old` :
                                 'no current stereo frame');
  } else if (!Number.isFinite(ageMs)) {
    add(Level.NO_SIGNAL, 'NO SIGNAL', 'stereo frame age not reported');
  } else if (ageMs > limitMs) {
    add(Level.NO_SIGNAL, 'NO SIGNAL', `stereo frame ${formatAge(ageMs)} old`);
  } else if (frame?.sequence !== undefined && nowMs - sequenceSinceMs > limitMs) {
    // The server says the frame is fresh but keeps reporting the same one: believe the sequence.
    add(Level.NO_SIGNAL, 'NO SIGNAL',
        `frame ${frame.sequence} unchanged for ${formatAge(nowMs - sequenceSinceMs)}`);
  }
}

function assessArm(fresh, add, joints) {
  // Two numbers, both checked against arm_limit_ms: arm_offset_ms is how far the joint sample
  // used for the shown frame is from that frame's capture (what the server's fresh.arm judges);
  // arm_age_ms is how old the newest joint sample was when the status was made (the joint feed
  // itself stopping). Neither is extrapolated: joint samples arrive far faster than the page
  // polls, so growing them by the poll interval would only make the banner flicker.
  const limitMs = fresh.arm_limit_ms;
  const offsetMs = fresh.arm_offset_ms;
  const ageMs = fresh.arm_age_ms;
  const over = (ms) => Number.isFinite(ms) && Number.isFinite(limitMs) && ms > limitMs;
  // The joint feed's own account, when it has one: which encoder went silent, and how.
  const why = inputFault(joints);
  const addArm = (level, title, detail, short) => add(level, title, detail + why, short);
  if (over(offsetMs)) {
    addArm(Level.STALE, 'STALE', `arm pose ${formatAge(offsetMs)} older than the image`,
        `arm pose ${formatAge(offsetMs)} old`);
  } else if (over(ageMs)) {
    addArm(Level.STALE, 'STALE', `arm pose ${formatAge(ageMs)} old`);
  } else if (fresh.arm !== true) {
    addArm(Level.STALE, 'STALE',
        Number.isFinite(ageMs) ? `arm pose ${formatAge(ageMs)} old` : 'no current arm pose');
  } else if (!Number.isFinite(offsetMs) && !Number.isFinite(ageMs)) {
    addArm(Level.STALE, 'STALE', 'arm pose age not reported');
  }
}

/** What the pilot calls each pipeline stage in a banner. */
const STAGE_TITLES = Object.freeze({
  capture: 'CAMERA ERROR',
  match: 'MATCHER ERROR',
  depth: 'DEPTH ERROR',
  encode: 'ENCODER ERROR',
});

function assessStages(failures, add) {
  // A stage whose last attempt failed: the frames behind the numbers stop coming (the stereo
  // check turns that into NO SIGNAL once the limit passes); until then say why, so the pilot
  // does not wait for a picture that is not coming. Recovered stages are history.
  if (!Array.isArray(failures)) return;
  for (const failure of failures) {
    if (failure?.state !== 'failing' && failure?.state !== 'down') continue;
    const title = STAGE_TITLES[failure.stage] ?? `${String(failure.stage).toUpperCase()} ERROR`;
    const retry = failure.state === 'down' ?
        `; down after ${failure.consecutive} failures in a row, retried once a second` :
        '';
    add(Level.WARNING, title, `${failure.last_error}${retry}`,
        failure.state === 'down' ? `${failure.stage} down` : `${failure.stage} failing`);
  }
}

function finish(banners, sinceStatusMs) {
  banners.sort((a, b) => RANK.indexOf(a.level) - RANK.indexOf(b.level));
  const level = banners.length > 0 ? banners[0].level : Level.OK;
  const trusted = level === Level.OK || level === Level.WARNING;
  return {level, trusted, banners, sinceStatusMs};
}
