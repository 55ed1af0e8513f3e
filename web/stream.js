// The video windows' decisions, pure (tests/browser/video_logic.test.mjs). The windows read
// their stream over fetch (web/lib/mjpeg.js), so they know the local arrival time and the part
// headers of the frame on screen; what they show follows from these functions. (The <img>
// watchdog that stood here before issue 10 could only guess at frames from the status.)

/** What the video says over the picture: {kind, title, detail, corner}; kind 'live' → nothing. */
export function videoVerdict({readerState, readerDetail = '', everDrawn, frameAgeMs, stereoLimitMs,
                              safety}) {
  const limit = Number.isFinite(stereoLimitMs) && stereoLimitMs > 0 ? stereoLimitMs : 1000;
  // The stream's own 401, or the status's (the page then shows nothing it saw before).
  if (readerState === 'signin' || safety?.level === 'signin')
    return {kind: 'signin', title: 'SIGN IN', detail: 'to see the video', corner: false};
  if (readerState === 'stopped')
    return {kind: 'waiting', title: 'VIDEO STOPPED', detail: readerDetail, corner: false};
  if (!everDrawn)
    return {kind: 'waiting', title: 'WAITING FOR VIDEO', detail: readerDetail, corner: false};
  if (readerState === 'reconnecting')
    return {kind: 'lost', title: 'VIDEO LOST — RECONNECTING', detail: readerDetail, corner: false};
  if (!(frameAgeMs <= limit)) {
    return {
      kind: 'frozen',
      title: 'VIDEO FROZEN',
      detail: `last frame ${formatSeconds(frameAgeMs)} ago (limit ${formatSeconds(limit)})`,
      corner: false,
    };
  }
  if (safety && safety.trusted === false) {
    return {
      kind: 'untrusted',
      title: safety.title || 'NOT LIVE',
      detail: safety.detail || '',
      corner: true,
    };
  }
  return {kind: 'live', title: '', detail: '', corner: false};
}

function formatSeconds(ms) {
  if (!Number.isFinite(ms)) return '? s';
  return `${(Math.max(0, ms) / 1000).toFixed(1)} s`;
}

/**
 * The nearest-surface distance of the frame on screen: from its part headers, else from the
 * telemetry frame of the same sequence (a server without the headers), else none.
 * Returns {mm, pixel: {u, v} in this image's pixels | null, sequence, source}.
 */
export function frameDistance(info, telemetryFrame, bitmapSize) {
  const sequence = info?.sequence ?? null;
  if (info && info.nearestMm !== null)
    return {mm: info.nearestMm, pixel: info.nearestPixel, sequence, source: 'header'};
  const nearest = telemetryFrame?.nearest_surface;
  if (sequence !== null && telemetryFrame?.sequence === sequence && nearest &&
      Number.isFinite(nearest.distance_mm)) {
    // Telemetry's pixel is in the full frame; the image may be scaled (thin link).
    let pixel = null;
    const full = info.frameSize;
    if (Array.isArray(nearest.pixel) && full && bitmapSize) {
      pixel = {
        u: Math.round(nearest.pixel[0] * bitmapSize.width / full.width),
        v: Math.round(nearest.pixel[1] * bitmapSize.height / full.height),
      };
    }
    return {mm: nearest.distance_mm, pixel, sequence, source: 'telemetry'};
  }
  return {mm: null, pixel: null, sequence, source: 'none'};
}

/**
 * The readout beside the picture. `current` is false whenever the frame is too old, the video
 * is not live or the safety verdict distrusts the inputs: the number is then struck.
 */
export function readoutView({mm, sequence, verdict}) {
  const hasNumber = Number.isFinite(mm);
  const current = verdict.kind === 'live';
  let state;
  if (verdict.kind === 'signin')
    state = 'SIGN IN to see the distances';
  else if (verdict.kind === 'waiting')
    state = 'NO DATA';
  else if (!current)
    state = `NOT CURRENT — ${verdict.title.toLowerCase()}`;
  else
    state = hasNumber ? 'LIVE' : 'NO READING — too few valid points';
  const showNumber = hasNumber && verdict.kind !== 'signin' && verdict.kind !== 'waiting';
  return {
    number: showNumber ? String(Math.round(mm)) : '—',
    unit: showNumber ? 'mm' : '',
    sequence: Number.isInteger(sequence) && verdict.kind !== 'signin' ? `frame #${sequence}` : '',
    state,
    current,
    hasNumber: showNumber,
  };
}

/** The proximity alarm: only for a current reading under a threshold above 0 (0 = off). */
export function alarmView({mm, current, thresholdMm}) {
  const armed = Number.isFinite(thresholdMm) && thresholdMm > 0;
  const alarm = armed && current && Number.isFinite(mm) && mm < thresholdMm;
  return {
    armed,
    alarm,
    text: alarm ? `PROXIMITY — ${Math.round(mm)} mm, under ${Math.round(thresholdMm)} mm` :
        armed   ? `alarm under ${Math.round(thresholdMm)} mm` :
                  'proximity alarm off',
  };
}

/**
 * Where pixel (u, v)'s centre is in the image, as fractions of its width and height (the marker
 * is placed in a box of exactly the image's shape, so CSS percentages follow every resize), or
 * null when the pixel is outside the image.
 */
export function markerPosition(pixel, imageWidth, imageHeight) {
  if (!pixel || !(imageWidth > 0 && imageHeight > 0)) return null;
  if (pixel.u < 0 || pixel.v < 0 || pixel.u >= imageWidth || pixel.v >= imageHeight) return null;
  return {x: (pixel.u + 0.5) / imageWidth, y: (pixel.v + 0.5) / imageHeight};
}

// Bounds of the overlay parameters (shared/config.schema.json /overlay): min in [0, 100000),
// max in (0, 100000], min < max; alpha in [0, 1].
export const RANGE_LIMIT_MM = 100000;
const MIN_GAP_MM = 1;

/** Alpha one step (±0.1) on, kept on the tenths and in 0 .. 1. */
export function stepAlpha(alpha, direction) {
  const base = Number.isFinite(alpha) ? alpha : 0.5;
  return Math.min(1, Math.max(0, Math.round((base + 0.1 * direction) * 10) / 10));
}

/**
 * The range after the key `-`/`=` (max −/+10 %) or with shift (min): {min_distance_mm,
 * max_distance_mm} changed by one step, whole millimetres, inside the schema's bounds and
 * min < max; null when nothing can change.
 */
export function stepRange({minMm, maxMm}, which, direction) {
  if (!Number.isFinite(minMm) || !Number.isFinite(maxMm)) return null;
  if (which === 'max') {
    const next = Math.round(maxMm * (1 + 0.1 * direction));
    const max = Math.min(RANGE_LIMIT_MM, Math.max(minMm + MIN_GAP_MM, next));
    return max === maxMm ? null : {max_distance_mm: max};
  }
  // 10 % of 0 is 0: from the bottom the minimum moves by 10 mm.
  const next = Math.round(minMm === 0 && direction > 0 ? 10 : minMm * (1 + 0.1 * direction));
  const min = Math.max(0, Math.min(maxMm - MIN_GAP_MM, next));
  return min === minMm ? null : {min_distance_mm: min};
}

/**
 * A legend handle dragged to position t (0 = the scale's top/near end, 1 = its far end, beyond
 * either allowed) of the range the drag started from: the new value of `which`, whole mm,
 * inside the bounds and never crossing the other end.
 */
export function dragRange(startRange, which, t) {
  const {minMm, maxMm} = startRange;
  const value = Math.round(minMm + t * (maxMm - minMm));
  if (which === 'min') return {min_distance_mm: Math.max(0, Math.min(maxMm - MIN_GAP_MM, value))};
  return {max_distance_mm: Math.min(RANGE_LIMIT_MM, Math.max(minMm + MIN_GAP_MM, value))};
}

/**
 * Sends the newest of a stream of changes (a drag, a slider) without piling requests up: at
 * most one request in flight; values set meanwhile replace each other and the newest goes
 * when the answer comes; finish() makes sure the last value is sent. `send(value)` returns a
 * promise of {ok, message}; `onResult(result, value)` hears each answer.
 */
export class CoalescedSender {
  constructor(send, onResult = () => {}, {merge = (older, newer) => newer} = {}) {
    this.send = send;
    this.onResult = onResult;
    this.merge = merge;
    this.inFlight = false;
    this.pending = undefined;
    this.lastSent = undefined;
    this.idle = Promise.resolve();
  }

  /** True while a value waits or is being sent. */
  get busy() {
    return this.inFlight || this.pending !== undefined;
  }

  set(value) {
    // Merge patches of different fields (alpha, then min) must not drop each other.
    this.pending = this.pending === undefined ? value : this.merge(this.pending, value);
    if (!this.inFlight) this.flush();
  }

  /** The final value on release: sent unless it is the one sent last. */
  finish(value) {
    if (!this.inFlight && this.pending === undefined && sameValue(value, this.lastSent)) return;
    this.set(value);
  }

  flush() {
    if (this.pending === undefined) return;
    const value = this.pending;
    this.pending = undefined;
    this.inFlight = true;
    this.lastSent = value;
    this.idle = Promise.resolve(this.send(value))
                    .catch((error) => ({ok: false, message: String(error?.message ?? error)}))
                    .then((result) => {
                      this.inFlight = false;
                      this.onResult(result, value);
                      this.flush();
                    });
  }
}

function sameValue(a, b) {
  return JSON.stringify(a) === JSON.stringify(b);
}

/** The message to show for a refused PATCH: the server's words, with the field they name. */
export function refusalText(result) {
  if (result.ok) return '';
  const problem = result.problem;
  if (problem && typeof problem === 'object') {
    const first = Array.isArray(problem.problems) ? problem.problems[0] : null;
    const said = String(problem.message ?? problem.code ?? 'the server said no');
    const where = first?.path && !said.includes(first.path) ? ` (${first.path})` : '';
    return `Refused: ${said}${where} (${result.status})`;
  }
  if (result.error) return `Not sent: ${result.error}`;
  return `Refused (${result.status ?? 'no answer'})`;
}

/** The file name a snapshot is saved under: "overlay-1519.jpg". */
export function snapshotFileName(kind, sequence, fallbackSequence) {
  const extension = {overlay: 'jpg', distance: 'png', cloud: 'ply'}[kind];
  if (!extension) throw new Error(`snapshot kind "${kind}": expected overlay, distance or cloud`);
  const text = typeof sequence === 'string' ? sequence.trim() : '';
  const seq = /^\d{1,15}$/.test(text) ? text :
      Number.isInteger(fallbackSequence) ? String(fallbackSequence) : 'unknown';
  return `${kind}-${seq}.${extension}`;
}

