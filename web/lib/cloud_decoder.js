// Runs cloud decoding in a module worker (cloud_decode_worker.js), one message at a time and the
// newest first: a cloud that arrives while one is being decoded replaces any that waits, so a
// slow page draws the latest cloud rather than a growing queue of old ones. Without workers it
// decodes on the page's thread (same order, same answers).
import {decodeCloud} from '../shared/cloud.mjs';

export class CloudDecoder {
  /** @param {(result: {cloud, decodeMs, tag}) => void} onDecoded  @param {(message) => void} onError */
  constructor(onDecoded, onError, {useWorker = typeof Worker !== 'undefined'} = {}) {
    this.onDecoded = onDecoded;
    this.onError = onError;
    this.busy = false;
    this.waiting = null;  // the newest message not yet decoded
    this.nextId = 1;
    this.dropped = 0;     // messages replaced before they were decoded
    this.worker = null;
    if (useWorker) {
      try {
        this.worker = new Worker(new URL('./cloud_decode_worker.js', import.meta.url), {type: 'module'});
        this.worker.onmessage = (event) => this.finished(event.data);
        this.worker.onerror = (event) => {
          // A worker that cannot start (e.g. a blocked module): decode here from now on.
          event.preventDefault?.();
          this.worker?.terminate();
          this.worker = null;
          this.onError(`cloud decoding worker failed (${event.message ?? 'no reason given'}); decoding on the page`);
          this.busy = false;
          this.pump();
        };
      } catch (error) {
        this.worker = null;
      }
    }
  }

  get inWorker() {
    return this.worker !== null;
  }

  /**
   * Queues one cloud message (an ArrayBuffer, handed over: do not use it afterwards); `tag`
   * comes back with its result (e.g. its header and arrival time).
   */
  push(buffer, tag) {
    if (this.waiting) this.dropped++;
    this.waiting = {buffer, tag};
    this.pump();
  }

  pump() {
    if (this.busy || !this.waiting || this.disposed) return;
    const {buffer, tag} = this.waiting;
    this.waiting = null;
    this.busy = true;
    const id = this.nextId++;
    this.tag = tag;
    if (this.worker) {
      this.worker.postMessage({id, buffer}, [buffer]);
      return;
    }
    const started = performance.now();
    decodeCloud(buffer).then(
        (cloud) => this.finished({id, ok: true, cloud, decodeMs: performance.now() - started}),
        (error) => this.finished({id, ok: false, message: String(error?.message ?? error)}));
  }

  finished(result) {
    this.busy = false;
    if (this.disposed) return;
    if (result.ok)
      this.onDecoded({...result, tag: this.tag});
    else
      this.onError(`cloud message refused: ${result.message}`);
    this.pump();
  }

  dispose() {
    this.disposed = true;
    this.waiting = null;
    this.worker?.terminate();
    this.worker = null;
  }
}
