// Keeps /ws/v1/cloud connected: full mode normally, thin when the link is thin (the control
// message of shared/cloud.md), reconnecting with back-off. A browser does not say why an upgrade
// failed, so a socket that closes without opening is followed by a status probe: 401 means
// sign-in is needed (then it waits for a session change instead of retrying into a refusal).
import {cloudControlMessage, cloudSocketUrl, describeRefusal, nextBackoffMs} from './cloud_view.js';

export class CloudSocket {
  /**
   * @param {object} o
   * @param {string} o.pageUrl  the page's URL (document.baseURI)
   * @param {(buffer: ArrayBuffer) => void} o.onCloud  each binary message
   * @param {(state: {state, text}) => void} o.onState  connecting | open | retrying | signin | refused | lost
   * @param {(bytes: number) => void} o.onBytes  bytes received
   * @param {(method, path) => Promise<{ok, status, error}>} o.probe  an HTTP request (ctx.api.request)
   * @param {boolean} o.thin
   */
  constructor({pageUrl, onCloud, onState, onBytes, probe, thin}) {
    this.url = cloudSocketUrl(pageUrl);
    this.onCloud = onCloud;
    this.onState = onState;
    this.onBytes = onBytes;
    this.probe = probe;
    this.thin = Boolean(thin);
    this.backoffMs = null;
    this.timer = null;
    this.socket = null;
    this.disposed = false;
    this.connect();
  }

  connect() {
    if (this.disposed) return;
    clearTimeout(this.timer);
    this.timer = null;
    this.onState({state: 'connecting', text: 'Connecting to the cloud…'});
    let socket;
    try {
      socket = new WebSocket(this.url);
    } catch (error) {
      this.retry(`cannot open ${this.url}: ${error.message}`);
      return;
    }
    socket.binaryType = 'arraybuffer';
    let opened = false;
    socket.onopen = () => {
      opened = true;
      // Full is what a socket gets without asking; thin has to be asked for.
      if (this.thin) socket.send(cloudControlMessage(true));
      this.onState({state: 'open', text: this.thin ? 'Thin link: 1 cloud/s, every 4th pixel' : 'Full cloud'});
    };
    socket.onmessage = (event) => {
      if (typeof event.data === 'string') {
        this.onBytes(event.data.length);
        this.reply(event.data);
        return;
      }
      this.backoffMs = null;  // it works: the next failure starts the back-off afresh
      this.onBytes(event.data.byteLength);
      this.onCloud(event.data);
    };
    socket.onclose = (event) => {
      if (this.socket !== socket) return;
      this.socket = null;
      if (this.disposed) return;
      if (opened)
        this.retry(`the cloud socket closed (${event.code}${event.reason ? ': ' + event.reason : ''})`);
      else
        this.refused();
    };
    this.socket = socket;
  }

  /** A text reply: `subscribed` needs nothing; `error` names a control message we got wrong. */
  reply(text) {
    let message;
    try {
      message = JSON.parse(text);
    } catch {
      return;
    }
    if (message?.type === 'error')
      this.onState({state: 'open', text: `The server refused the cloud mode: ${message.error?.message ?? 'no reason given'}`});
  }

  async refused() {
    let probe;
    try {
      probe = await this.probe('GET', 'api/v1/status');
    } catch (error) {
      probe = {ok: false, status: 0, error: String(error)};
    }
    if (this.disposed || this.socket) return;
    const verdict = describeRefusal(probe);
    if (verdict.state === 'signin') {
      // Retrying into a 401 only fills the server's log; a sign-in (session change) reconnects.
      this.onState(verdict);
      this.backoffMs = null;
      return;
    }
    this.retry(verdict.text, verdict.state);
  }

  retry(why, state = 'retrying') {
    if (this.disposed) return;
    this.backoffMs = nextBackoffMs(this.backoffMs);
    this.onState({state, text: `${why} Retrying in ${(this.backoffMs / 1000).toFixed(1)} s.`});
    clearTimeout(this.timer);
    this.timer = setTimeout(() => this.connect(), this.backoffMs);
  }

  /** The thin-link switch: tells an open socket at once. */
  setThin(thin) {
    thin = Boolean(thin);
    if (thin === this.thin) return;
    this.thin = thin;
    if (this.socket?.readyState === WebSocket.OPEN) {
      this.socket.send(cloudControlMessage(thin));
      this.onState({state: 'open', text: thin ? 'Thin link: 1 cloud/s, every 4th pixel' : 'Full cloud'});
    }
  }

  /** The server answers again: try now unless connected. */
  reconnectNow() {
    if (this.disposed || this.socket) return;
    this.backoffMs = null;
    this.connect();
  }

  /** A sign-in or sign-out: a socket opened with the old credentials is opened again. */
  restart() {
    if (this.disposed) return;
    const socket = this.socket;
    this.socket = null;
    socket?.close(1000, 'credentials changed');
    this.backoffMs = null;
    this.connect();
  }

  dispose() {
    this.disposed = true;
    clearTimeout(this.timer);
    const socket = this.socket;
    this.socket = null;
    socket?.close(1000, 'window closed');
  }
}
