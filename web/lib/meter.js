// Counts the bytes each kind of traffic brings, so the top bar can show the bandwidth in use
// (the thin-link switch is worth nothing if the pilot cannot see what it saves). Pure: the
// clock is injected, so it runs under node.

export const METER_KINDS = Object.freeze(['video', 'cloud', 'telemetry', 'api']);
export const METER_WINDOW_MS = 5000;
// Samples are summed per bucket: a 30 fps stream must not grow an array without bound.
const BUCKET_MS = 250;

export class Meter {
  /** @param {() => number} now  a monotonic millisecond clock */
  constructor(now = () => performance.now(), windowMs = METER_WINDOW_MS) {
    this.now = now;
    this.windowMs = windowMs;
    this.buckets = [];  // [{startMs, bytes: {video, cloud, telemetry, api}}], oldest first
  }

  add(kind, bytes) {
    if (!METER_KINDS.includes(kind))
      throw new Error(`meter: unknown kind "${kind}"; expected one of ${METER_KINDS.join(', ')}`);
    if (!Number.isFinite(bytes) || bytes < 0) return;
    const now = this.now();
    let last = this.buckets[this.buckets.length - 1];
    if (!last || now - last.startMs >= BUCKET_MS) {
      last = {startMs: now, bytes: {video: 0, cloud: 0, telemetry: 0, api: 0}};
      this.buckets.push(last);
    }
    last.bytes[kind] += bytes;
    this.prune(now);
  }

  /** Bytes per second of each kind over the last window, and their total. */
  rates() {
    const now = this.now();
    this.prune(now);
    const sums = {video: 0, cloud: 0, telemetry: 0, api: 0};
    for (const bucket of this.buckets)
      for (const kind of METER_KINDS) sums[kind] += bucket.bytes[kind];
    const seconds = this.windowMs / 1000;
    const rates = {};
    let total = 0;
    for (const kind of METER_KINDS) {
      rates[kind] = sums[kind] / seconds;
      total += rates[kind];
    }
    rates.total = total;
    return rates;
  }

  prune(now) {
    while (this.buckets.length > 0 && now - this.buckets[0].startMs > this.windowMs)
      this.buckets.shift();
  }
}

/** "12.3 kB/s" (1 kB = 1000 bytes), "—" without a number. */
export function formatRate(bytesPerSecond) {
  if (!Number.isFinite(bytesPerSecond)) return '—';
  const kB = bytesPerSecond / 1000;
  if (kB >= 1000) return `${(kB / 1000).toFixed(1)} MB/s`;
  return `${kB < 10 ? kB.toFixed(1) : Math.round(kB)} kB/s`;
}
