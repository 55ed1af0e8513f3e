// The MJPEG reader of the video windows: the multipart/x-mixed-replace stream read over fetch()
// (not an <img>: the page must know which frame it shows, with the part's headers, and must see
// the status code, a broken connection and a stalled one).
//
// The server (server/net/http_format.cpp) writes each part as
//   --<boundary>\r\n <headers, incl. Content-Length>\r\n \r\n <JPEG bytes> \r\n
// and the next delimiter only when the next frame is ready, so a part with Content-Length is
// complete as soon as its bytes are in; only a part without one waits for the next delimiter.
//
// MjpegParser is pure (node-testable). MjpegReader adds fetch, decoding (newest complete part
// only) and reconnection.

/** A part larger than this is refused: a broken or hostile stream must not eat the memory. */
export const MAX_PART_BYTES = 16 * 1024 * 1024;
/** A part's header block larger than this is refused (the server's are a few hundred bytes). */
export const MAX_HEADER_BYTES = 16 * 1024;

export const RETRY_MIN_MS = 500;
export const RETRY_MAX_MS = 10000;
/** No byte for this long on an open stream: the connection is stalled; open a new one. */
export const STALL_MS = 5000;

const CR = 13;
const LF = 10;
const textDecoder = new TextDecoder('latin1');
const textEncoder = new TextEncoder();

/**
 * The boundary of a multipart Content-Type ("multipart/x-mixed-replace;boundary=abc"):
 * {boundary} or {error} naming what was wrong.
 */
export function boundaryFromContentType(contentType) {
  if (typeof contentType !== 'string' || contentType === '')
    return {error: 'the stream has no Content-Type; expected multipart/x-mixed-replace'};
  const [type, ...params] = contentType.split(';');
  if (!/^\s*multipart\/x-mixed-replace\s*$/i.test(type))
    return {error: `the stream is "${type.trim()}"; expected multipart/x-mixed-replace`};
  for (const param of params) {
    const eq = param.indexOf('=');
    if (eq < 0) continue;
    if (param.slice(0, eq).trim().toLowerCase() !== 'boundary') continue;
    let value = param.slice(eq + 1).trim();
    if (value.length >= 2 && value.startsWith('"') && value.endsWith('"'))
      value = value.slice(1, -1);
    // Some servers write the leading dashes into the parameter too; the delimiter adds its own.
    if (value.startsWith('--')) value = value.slice(2);
    if (value === '' || value.length > 70)
      return {error: 'the stream\'s boundary must be 1 to 70 characters (RFC 2046)'};
    return {boundary: value};
  }
  return {error: 'the stream\'s Content-Type has no boundary parameter'};
}

/** Index of `needle` in `haystack[from, to)`, or -1. */
function indexOfBytes(haystack, needle, from, to) {
  const first = needle[0];
  const last = to - needle.length;
  outer: for (let i = haystack.indexOf(first, from); i !== -1 && i <= last;
       i = haystack.indexOf(first, i + 1)) {
    for (let k = 1; k < needle.length; k++)
      if (haystack[i + k] !== needle[k]) continue outer;
    return i;
  }
  return -1;
}

/**
 * Header lines to an object keyed by lower-case name; {headers} or {error}.
 * Folded (obsolete) continuation lines are refused: the server never writes them.
 */
export function parseHeaderBlock(text) {
  const headers = {};
  for (const line of text.split('\r\n')) {
    if (line === '') continue;
    const colon = line.indexOf(':');
    if (colon <= 0 || /^\s/.test(line))
      return {error: `malformed part header line "${line.slice(0, 60)}"; expected "Name: value"`};
    headers[line.slice(0, colon).trim().toLowerCase()] = line.slice(colon + 1).trim();
  }
  return {headers};
}

/**
 * Splits a multipart/x-mixed-replace byte stream into parts. push() takes chunks as they come
 * (cut anywhere) and returns the parts completed by them: [{headers, bytes}], `headers` keyed by
 * lower-case name, `bytes` a Uint8Array of its own. A malformed stream sets `error` (a message
 * naming what was wrong and what was expected) and push() returns nothing more after it.
 */
export class MjpegParser {
  constructor(boundary, {maxPartBytes = MAX_PART_BYTES, maxHeaderBytes = MAX_HEADER_BYTES} = {}) {
    this.dashBoundary = textEncoder.encode(`--${boundary}`);
    this.delimiter = textEncoder.encode(`\r\n--${boundary}`);
    this.headerEnd = textEncoder.encode('\r\n\r\n');
    this.maxPartBytes = maxPartBytes;
    this.maxHeaderBytes = maxHeaderBytes;
    this.buffer = new Uint8Array(64 * 1024);
    this.start = 0;  // first unread byte
    this.end = 0;    // one past the last byte
    this.scanFrom = 0;  // where the search for a marker resumes (what is before was searched)
    this.state = 'preamble';  // preamble | headers | body | closed
    this.headers = null;
    this.bodyLength = null;  // Content-Length of the current part, or null when absent
    this.error = null;
    this.partsSeen = 0;
  }

  /** @param {Uint8Array} chunk  @returns {{headers: object, bytes: Uint8Array}[]} */
  push(chunk) {
    if (this.error !== null || this.state === 'closed') return [];
    this.append(chunk);
    const parts = [];
    while (this.error === null) {
      const progressed = this.step(parts);
      if (!progressed) break;
    }
    return parts;
  }

  append(chunk) {
    const needed = this.end - this.start + chunk.length;
    if (this.start > 0 && needed <= this.buffer.length) {
      this.buffer.copyWithin(0, this.start, this.end);
    } else if (needed > this.buffer.length) {
      let size = this.buffer.length;
      while (size < needed) size *= 2;
      const grown = new Uint8Array(size);
      grown.set(this.buffer.subarray(this.start, this.end));
      this.buffer = grown;
    }
    this.scanFrom -= this.start;
    this.end -= this.start;
    this.start = 0;
    this.buffer.set(chunk, this.end);
    this.end += chunk.length;
  }

  fail(message) {
    this.error = message;
    this.buffer = new Uint8Array(0);
    this.start = this.end = this.scanFrom = 0;
  }

  /** One state transition if the buffered bytes allow it; false when more bytes are needed. */
  step(parts) {
    const {buffer} = this;
    if (this.state === 'preamble') {
      const at = indexOfBytes(buffer, this.dashBoundary, Math.max(this.start, this.scanFrom), this.end);
      if (at < 0) {
        if (this.end - this.start > this.maxHeaderBytes)
          this.fail(`no "--${textDecoder.decode(this.dashBoundary.subarray(2))}" boundary in the first ${
              this.maxHeaderBytes} bytes of the stream; expected multipart parts`);
        else
          this.scanFrom = Math.max(this.start, this.end - this.dashBoundary.length + 1);
        return false;
      }
      return this.afterBoundary(at + this.dashBoundary.length);
    }
    if (this.state === 'headers') {
      const at = indexOfBytes(buffer, this.headerEnd, Math.max(this.start, this.scanFrom), this.end);
      if (at < 0) {
        if (this.end - this.start > this.maxHeaderBytes)
          this.fail(`part ${this.partsSeen + 1}'s headers are longer than ${
              this.maxHeaderBytes} bytes; expected a few header lines`);
        else
          this.scanFrom = Math.max(this.start, this.end - this.headerEnd.length + 1);
        return false;
      }
      const {headers, error} = parseHeaderBlock(textDecoder.decode(buffer.subarray(this.start, at)));
      if (error) {
        this.fail(`part ${this.partsSeen + 1}: ${error}`);
        return false;
      }
      this.headers = headers;
      this.bodyLength = null;
      if (headers['content-length'] !== undefined) {
        const text = headers['content-length'];
        const length = /^\d{1,12}$/.test(text) ? Number(text) : NaN;
        if (!Number.isSafeInteger(length)) {
          this.fail(`part ${this.partsSeen + 1}: Content-Length "${
              text.slice(0, 20)}" is not a whole number of bytes`);
          return false;
        }
        if (length > this.maxPartBytes) {
          this.fail(`part ${this.partsSeen + 1} is ${length} bytes; at most ${
              this.maxPartBytes} are accepted`);
          return false;
        }
        this.bodyLength = length;
      }
      this.start = at + this.headerEnd.length;
      this.scanFrom = this.start;
      this.state = 'body';
      return true;
    }
    if (this.state === 'body') {
      if (this.bodyLength !== null) {
        if (this.end - this.start < this.bodyLength) return false;
        const bodyEnd = this.start + this.bodyLength;
        this.emit(parts, bodyEnd);
        // What follows is CRLF and the next delimiter, which may come much later.
        this.start = bodyEnd;
        this.scanFrom = bodyEnd;
        this.state = 'preamble';
        return true;
      }
      const at = indexOfBytes(buffer, this.delimiter, Math.max(this.start, this.scanFrom), this.end);
      if (at < 0) {
        if (this.end - this.start > this.maxPartBytes)
          this.fail(`part ${this.partsSeen + 1} is longer than ${
              this.maxPartBytes} bytes without a boundary; at most ${
              this.maxPartBytes} are accepted`);
        else
          this.scanFrom = Math.max(this.start, this.end - this.delimiter.length + 1);
        return false;
      }
      this.emit(parts, at);
      return this.afterBoundary(at + this.delimiter.length);
    }
    return false;
  }

  /** After "--boundary": "--" closes the stream, CRLF opens a part's headers. */
  afterBoundary(at) {
    if (this.end - at < 2) {
      // Keep the boundary in the buffer and look at it again with more bytes.
      this.start = at - this.dashBoundary.length;
      this.scanFrom = this.start;
      this.state = 'preamble';
      return false;
    }
    if (this.buffer[at] === 45 && this.buffer[at + 1] === 45) {  // "--"
      this.state = 'closed';
      return false;
    }
    // Transport padding (RFC 2046) may sit between the boundary and its CRLF.
    let i = at;
    while (i < this.end && (this.buffer[i] === 32 || this.buffer[i] === 9)) i++;
    if (this.end - i < 2) {
      this.start = at - this.dashBoundary.length;
      this.scanFrom = this.start;
      this.state = 'preamble';
      return false;
    }
    if (this.buffer[i] !== CR || this.buffer[i + 1] !== LF) {
      this.fail(`after boundary ${this.partsSeen + 1}: expected a line break, got byte ${
          this.buffer[i]}`);
      return false;
    }
    this.start = i + 2;
    this.scanFrom = this.start;
    this.state = 'headers';
    return true;
  }

  emit(parts, bodyEnd) {
    this.partsSeen++;
    parts.push({headers: this.headers, bytes: this.buffer.slice(this.start, bodyEnd)});
    this.headers = null;
  }
}

function finiteOrNull(text) {
  if (typeof text !== 'string' || !/^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/.test(text.trim()))
    return null;
  const value = Number(text);
  return Number.isFinite(value) ? value : null;
}

/**
 * What the window needs from a part's headers; a header absent or malformed is null (the window
 * then shows "—"), never a guess.
 *   sequence         X-Frame-Sequence (whole number)
 *   timestampS       X-Timestamp (Unix seconds of the capture)
 *   nearestMm        X-Nearest-Surface-mm
 *   nearestPixel     X-Nearest-Surface-Pixel "u,v" → {u, v} (pixels of this image)
 *   frameSize        X-Frame-Size "1280x960" → {width, height} (the full frame)
 *   armOffsetMs      X-Arm-Offset-ms
 */
export function partInfo(headers) {
  const sequenceText = headers['x-frame-sequence'];
  const sequence = typeof sequenceText === 'string' && /^\d{1,15}$/.test(sequenceText.trim()) ?
      Number(sequenceText) :
      null;
  let nearestPixel = null;
  const pixel = /^\s*(-?\d{1,6})\s*,\s*(-?\d{1,6})\s*$/.exec(headers['x-nearest-surface-pixel'] ?? '');
  if (pixel) nearestPixel = {u: Number(pixel[1]), v: Number(pixel[2])};
  let frameSize = null;
  const size = /^\s*(\d{1,6})\s*[x×]\s*(\d{1,6})\s*$/.exec(headers['x-frame-size'] ?? '');
  if (size && Number(size[1]) > 0 && Number(size[2]) > 0)
    frameSize = {width: Number(size[1]), height: Number(size[2])};
  const nearestMm = finiteOrNull(headers['x-nearest-surface-mm']);
  const armOffsetMs = finiteOrNull(headers['x-arm-offset-ms']);
  return {
    sequence,
    timestampS: finiteOrNull(headers['x-timestamp']),
    nearestMm: nearestMm !== null && nearestMm >= 0 ? nearestMm : null,
    nearestPixel,
    frameSize,
    armOffsetMs: armOffsetMs !== null && armOffsetMs >= 0 ? armOffsetMs : null,
  };
}

/** The back-off after `failures` consecutive failed connections (1 → 0.5 s, doubling, ≤ 10 s). */
export function retryDelayMs(failures) {
  return Math.min(RETRY_MAX_MS, RETRY_MIN_MS * 2 ** Math.max(0, failures - 1));
}

/** The stream URL with the query for the link: thin = fewer, smaller, rougher frames. */
export function streamUrl(path, {thin}) {
  // server/net/stream_query.cpp accepts fps (0.1..60), width (16..4096), quality (1..100).
  return thin ? `${path}?fps=2&width=640&quality=50` : path;
}

export const ReaderState = Object.freeze({
  CONNECTING: 'connecting',      // no frame on this connection yet
  LIVE: 'live',                  // frames are being drawn
  RECONNECTING: 'reconnecting',  // the last connection failed; waiting to try again
  SIGN_IN: 'signin',             // 401: needs a role; not retried until restart()
  STOPPED: 'stopped',            // disposed or stopped
});

/**
 * Reads one MJPEG stream and draws its newest frame on a canvas.
 *   onFrame({info, headers, bytes, bitmapWidth, bitmapHeight, arrivedMs, drawnMs})  after drawing
 *   onState(state, detail)  ReaderState and a sentence for the pilot
 *   onBytes(n)  every chunk received (the meter)
 * The canvas takes the size of the frames. `fetchImpl`/`decode` are injectable for tests.
 */
export class MjpegReader {
  constructor(canvas, {url, onFrame = () => {}, onState = () => {}, onBytes = () => {},
                       fetchImpl = (...a) => fetch(...a), decode = (blob) => createImageBitmap(blob),
                       stallMs = STALL_MS, maxPartBytes = MAX_PART_BYTES}) {
    this.canvas = canvas;
    this.context2d = canvas ? canvas.getContext('2d') : null;
    this.url = url;
    this.onFrame = onFrame;
    this.onState = onState;
    this.onBytes = onBytes;
    this.fetchImpl = fetchImpl;
    this.decode = decode;
    this.stallMs = stallMs;
    this.maxPartBytes = maxPartBytes;
    this.failures = 0;
    this.abort = null;
    this.retryTimer = null;
    this.stallTimer = null;
    this.connection = 0;  // counts connections: callbacks of an older one are dropped
    this.pending = null;  // the newest complete part not yet decoded
    this.decoding = false;
    this.state = null;
    this.framesDrawn = 0;
    this.framesDropped = 0;  // complete parts replaced by a newer one before their decode
  }

  start() {
    this.connect();
  }

  /** Opens a new connection now (another URL, signed in, the connection came back). */
  restart(url = this.url) {
    this.url = url;
    this.failures = 0;
    this.connect();
  }

  stop(reason = 'stopped') {
    this.close();
    this.setState(ReaderState.STOPPED, reason);
  }

  close() {
    this.connection++;
    clearTimeout(this.retryTimer);
    clearTimeout(this.stallTimer);
    this.retryTimer = this.stallTimer = null;
    this.abort?.abort();
    this.abort = null;
    this.pending = null;
  }

  setState(state, detail) {
    if (this.state === state && this.detail === detail) return;
    this.state = state;
    this.detail = detail;
    this.onState(state, detail);
  }

  armStallTimer(connection) {
    clearTimeout(this.stallTimer);
    this.stallTimer = setTimeout(() => {
      if (connection === this.connection)
        this.failed(connection, `no data for ${(this.stallMs / 1000).toFixed(0)} s`);
    }, this.stallMs);
  }

  async connect() {
    this.close();
    const connection = this.connection;
    const abort = new AbortController();
    this.abort = abort;
    // A reconnection keeps saying why it happened; a live picture stays live until it ages.
    if (this.state !== ReaderState.RECONNECTING && this.state !== ReaderState.LIVE)
      this.setState(ReaderState.CONNECTING, 'connecting…');
    this.armStallTimer(connection);
    let response;
    try {
      response = await this.fetchImpl(this.url, {signal: abort.signal, cache: 'no-store'});
    } catch (error) {
      if (connection === this.connection) this.failed(connection, 'server not reachable');
      return;
    }
    if (connection !== this.connection) {
      abort.abort();
      return;
    }
    if (response.status === 401) {
      this.close();
      this.setState(ReaderState.SIGN_IN, 'sign in to see the video');
      return;
    }
    if (!response.ok) {
      let message = `HTTP ${response.status}`;
      try {
        const body = await response.json();
        if (body?.error?.message) message += `: ${body.error.message}`;
      } catch {
        // No JSON: the status says enough.
      }
      if (connection === this.connection) this.failed(connection, message);
      return;
    }
    const {boundary, error} = boundaryFromContentType(response.headers.get('content-type'));
    if (error) {
      this.failed(connection, error);
      return;
    }
    const parser = new MjpegParser(boundary, {maxPartBytes: this.maxPartBytes});
    const reader = response.body.getReader();
    try {
      for (;;) {
        const {done, value} = await reader.read();
        if (connection !== this.connection) return;
        if (done) {
          this.failed(connection, 'the stream ended');
          return;
        }
        this.armStallTimer(connection);
        this.onBytes(value.length);
        const parts = parser.push(value);
        if (parser.error) {
          this.failed(connection, `broken stream: ${parser.error}`);
          return;
        }
        if (parts.length > 0) {
          const arrivedMs = performance.now();
          this.framesDropped += parts.length - 1 + (this.pending ? 1 : 0);
          this.pending = {...parts[parts.length - 1], arrivedMs, connection};
          this.decodeNewest();
        }
      }
    } catch (error) {
      if (connection === this.connection) this.failed(connection, 'the stream broke off');
    } finally {
      reader.releaseLock?.();
    }
  }

  failed(connection, reason) {
    if (connection !== this.connection) return;
    this.close();
    this.failures++;
    const waitMs = retryDelayMs(this.failures);
    this.setState(
        ReaderState.RECONNECTING, `${reason}; reconnecting in ${(waitMs / 1000).toFixed(1)} s`);
    const next = this.connection;
    this.retryTimer = setTimeout(() => {
      this.retryTimer = null;
      if (next === this.connection) this.connect();
    }, waitMs);
  }

  /** Decodes the newest complete part; parts arriving meanwhile replace each other. */
  async decodeNewest() {
    if (this.decoding || this.pending === null) return;
    const part = this.pending;
    this.pending = null;
    this.decoding = true;
    let bitmap = null;
    try {
      bitmap = await this.decode(new Blob([part.bytes], {type: part.headers['content-type'] || 'image/jpeg'}));
    } catch {
      bitmap = null;
    }
    this.decoding = false;
    if (part.connection === this.connection && bitmap) {
      if (this.canvas) {
        if (this.canvas.width !== bitmap.width) this.canvas.width = bitmap.width;
        if (this.canvas.height !== bitmap.height) this.canvas.height = bitmap.height;
        this.context2d.drawImage(bitmap, 0, 0);
      }
      this.framesDrawn++;
      this.failures = 0;
      this.setState(ReaderState.LIVE, '');
      this.onFrame({
        info: partInfo(part.headers),
        headers: part.headers,
        bytes: part.bytes.length,
        bitmapWidth: bitmap.width,
        bitmapHeight: bitmap.height,
        arrivedMs: part.arrivedMs,
        drawnMs: performance.now(),
      });
    }
    bitmap?.close?.();
    this.decodeNewest();
  }
}
