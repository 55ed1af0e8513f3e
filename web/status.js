// Polls /api/v1/status: one request in flight at a time, each aborted after a timeout shorter
// than the page's staleness limit, and slower polling (doubling, capped) while it fails so a
// dead or struggling server is not hammered.

export class StatusPoller {
  /**
   * @param {object} o
   * @param {string} o.url
   * @param {number} o.intervalMs  time between the end of one request and the next
   * @param {number} o.timeoutMs   a request still unanswered after this is aborted
   * @param {number} o.maxBackoffMs  the longest wait between attempts while failing
   * @param {(status: object) => void} o.onStatus
   * @param {(reason: string) => void} o.onFailure
   */
  constructor({url, intervalMs = 250, timeoutMs = 800, maxBackoffMs = 2000, onStatus, onFailure}) {
    Object.assign(this, {url, intervalMs, timeoutMs, maxBackoffMs, onStatus, onFailure});
    this.failures = 0;
    this.timer = null;
    this.running = false;
  }

  start() {
    if (this.running) return;
    this.running = true;
    this.poll();
  }

  stop() {
    this.running = false;
    clearTimeout(this.timer);
  }

  async poll() {
    const controller = new AbortController();
    const timeout = setTimeout(() => controller.abort(), this.timeoutMs);
    let status = null;
    let failure = null;
    try {
      const response = await fetch(this.url, {cache: 'no-store', signal: controller.signal});
      if (!response.ok) {
        failure = `status request answered HTTP ${response.status}`;
      } else {
        try {
          status = await response.json();
        } catch (error) {
          if (controller.signal.aborted) throw error;
          failure = 'status document is not valid JSON';
        }
        if (status !== null && (typeof status !== 'object' || Array.isArray(status))) {
          status = null;
          failure = 'status document is not a JSON object';
        }
      }
    } catch (error) {
      failure = controller.signal.aborted ? `status request timed out after ${this.timeoutMs} ms` :
                                            'server not reachable';
    } finally {
      clearTimeout(timeout);
    }
    if (!this.running) return;
    if (failure === null) {
      this.failures = 0;
      this.onStatus(status);
    } else {
      this.failures++;
      this.onFailure(failure);
    }
    const delay = this.failures === 0 ?
        this.intervalMs :
        Math.min(this.maxBackoffMs, this.intervalMs * 2 ** Math.min(this.failures, 10));
    this.timer = setTimeout(() => this.poll(), delay);
  }
}
