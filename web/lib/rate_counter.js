// Events per second over a sliding window of event times (video frames drawn, clouds drawn).

export class RateCounter {
  /** @param {number} windowMs  events older than this are forgotten */
  constructor(windowMs = 2000) {
    this.windowMs = windowMs;
    this.times = [];
  }

  add(nowMs) {
    this.times.push(nowMs);
    this.trim(nowMs);
  }

  trim(nowMs) {
    while (this.times.length > 0 && this.times[0] < nowMs - this.windowMs) this.times.shift();
  }

  /**
   * Per second, from the intervals between the events still in the window (n events span n - 1
   * intervals); 0 with fewer than two. A stream that stops reads 0 once its events age out.
   */
  rate(nowMs) {
    this.trim(nowMs);
    if (this.times.length < 2) return 0;
    const span = Math.max(this.times[this.times.length - 1] - this.times[0], 1);
    return (this.times.length - 1) * 1000 / span;
  }
}
