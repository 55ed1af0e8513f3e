// The /ws/v1/telemetry client: one socket, reopened after a loss (0.5 s doubling to 5 s), its
// rate asked for by a {"rate_hz": r} control message (lower on a thin link), every message's
// bytes counted as 'telemetry'. Frames are kept by sequence (the last 64) so that a video part
// can be matched to the telemetry of the same frame.

export const TELEMETRY_PATH = 'ws/v1/telemetry';
export const RATE_HZ = Object.freeze({normal: 30, thin: 2});
// Enough for a cloud drawn seconds late (a software renderer on a loaded machine) to find its
// frame: ~20 s at the dive's rate, a few hundred kB.
export const FRAMES_KEPT = 256;
const RECONNECT_MIN_MS = 500;
const RECONNECT_MAX_MS = 5000;

/** ws: or wss: URL of `path` relative to the page at `pageUrl`. */
export function socketUrl(path, pageUrl) {
  const url = new URL(path, pageUrl);
  url.protocol = url.protocol === 'https:' ? 'wss:' : 'ws:';
  return url.href;
}

/** Keeps the last `capacity` frames by sequence. Pure. */
export class FrameHistory {
  constructor(capacity = FRAMES_KEPT) {
    this.capacity = capacity;
    this.bySequence = new Map();
  }
  add(frame) {
    if (!Number.isInteger(frame?.sequence)) return;
    this.bySequence.delete(frame.sequence);
    this.bySequence.set(frame.sequence, frame);
    while (this.bySequence.size > this.capacity)
      this.bySequence.delete(this.bySequence.keys().next().value);
  }
  get(sequence) {
    return this.bySequence.get(sequence) ?? null;
  }
  clear() {
    this.bySequence.clear();
  }
}

export class TelemetryClient {
  /**
   * @param {object} o
   * @param {string} o.url  ws URL
   * @param {import('./meter.js').Meter} o.meter
   * @param {(message: object) => void} o.onMessage  every parsed message (frame, params, …)
   * @param {(state: 'connecting'|'open'|'closed') => void} [o.onState]
   * @param {typeof WebSocket} [o.WebSocketImpl]
   */
  constructor({url, meter, onMessage, onState = () => {}, WebSocketImpl = globalThis.WebSocket}) {
    Object.assign(this, {url, meter, onMessage, onState, WebSocketImpl});
    this.rateHz = RATE_HZ.normal;
    this.socket = null;
    this.timer = null;
    this.running = false;
    this.failures = 0;
    this.state = 'closed';
  }

  start() {
    if (this.running) return;
    this.running = true;
    this.open();
  }

  stop() {
    this.running = false;
    clearTimeout(this.timer);
    const socket = this.socket;
    this.socket = null;
    if (socket) socket.close(1000, 'page closed the telemetry');
    this.setState('closed');
  }

  /** Closes and opens again at once (e.g. after a sign-in: the old socket had no role). */
  restart() {
    this.stop();
    this.failures = 0;
    this.start();
  }

  setRate(rateHz) {
    this.rateHz = rateHz;
    this.sendRate();
  }

  sendRate() {
    if (this.socket?.readyState === 1) {
      const text = JSON.stringify({rate_hz: this.rateHz});
      this.meter.add('telemetry', text.length);
      this.socket.send(text);
    }
  }

  open() {
    this.setState('connecting');
    let socket;
    try {
      socket = new this.WebSocketImpl(this.url);
    } catch {
      this.scheduleReconnect();
      return;
    }
    this.socket = socket;
    socket.addEventListener('open', () => {
      if (socket !== this.socket) return;
      this.failures = 0;
      this.setState('open');
      this.sendRate();
    });
    socket.addEventListener('message', (event) => {
      if (socket !== this.socket || typeof event.data !== 'string') return;
      this.meter.add('telemetry', event.data.length);
      let message;
      try {
        message = JSON.parse(event.data);
      } catch {
        return;  // not ours to interpret; the schema promises JSON
      }
      if (message && typeof message === 'object') this.onMessage(message);
    });
    socket.addEventListener('close', () => {
      if (socket !== this.socket) return;
      this.socket = null;
      this.setState('closed');
      this.scheduleReconnect();
    });
  }

  scheduleReconnect() {
    if (!this.running) return;
    this.failures++;
    const delay = Math.min(RECONNECT_MAX_MS, RECONNECT_MIN_MS * 2 ** Math.min(this.failures - 1, 8));
    clearTimeout(this.timer);
    this.timer = setTimeout(() => {
      if (this.running) this.open();
    }, delay);
  }

  setState(state) {
    if (state === this.state) return;
    this.state = state;
    this.onState(state);
  }
}
