// Raw HTTP helpers: requests whose path is sent exactly as given (fetch normalises "/../"),
// and a multipart/x-mixed-replace (MJPEG) reader.

import http from 'node:http';

// Unix time now in milliseconds with sub-millisecond resolution.
export function unixNowMs() {
  return performance.timeOrigin + performance.now();
}

// GET with the path untouched. Resolves { status, headers, body: Buffer }.
export function rawGet(host, port, path, { method = 'GET', timeoutMs = 5000 } = {}) {
  return new Promise((resolve, reject) => {
    const request = http.request({ host, port, path, method, agent: false }, (response) => {
      const chunks = [];
      response.on('data', (chunk) => chunks.push(chunk));
      response.on('end', () => resolve({
        status: response.statusCode, headers: response.headers, body: Buffer.concat(chunks),
      }));
      response.on('error', reject);
    });
    request.setTimeout(timeoutMs, () => request.destroy(new Error(`timeout on ${path}`)));
    request.on('error', reject);
    request.end();
  });
}

// Reads `count` parts of an MJPEG stream. Each part: { headers (lower-case), body, receivedMs }.
// Resolves { responseHeaders, parts }.
export function readMjpegParts(host, port, path, count, { timeoutMs = 20000 } = {}) {
  return new Promise((resolve, reject) => {
    const parts = [];
    let responseHeaders = null;
    let buffer = Buffer.alloc(0);
    const request = http.get({ host, port, path, agent: false }, (response) => {
      responseHeaders = response.headers;
      if (response.statusCode !== 200) {
        reject(new Error(`status ${response.statusCode} for ${path}`));
        request.destroy();
        return;
      }
      const boundary = /boundary=([^;]+)/.exec(response.headers['content-type'] ?? '')?.[1];
      if (!boundary) {
        reject(new Error(`no boundary in ${response.headers['content-type']}`));
        request.destroy();
        return;
      }
      const delimiter = Buffer.from(`--${boundary}\r\n`);
      response.on('data', (chunk) => {
        buffer = Buffer.concat([buffer, chunk]);
        while (parts.length < count) {
          const start = buffer.indexOf(delimiter);
          if (start < 0) break;
          const headerEnd = buffer.indexOf('\r\n\r\n', start);
          if (headerEnd < 0) break;
          const headers = {};
          for (const line of buffer.subarray(start + delimiter.length, headerEnd)
                                   .toString('latin1').split('\r\n')) {
            const colon = line.indexOf(':');
            headers[line.slice(0, colon).trim().toLowerCase()] = line.slice(colon + 1).trim();
          }
          const length = Number(headers['content-length']);
          if (!Number.isInteger(length)) {
            reject(new Error(`part without Content-Length: ${JSON.stringify(headers)}`));
            request.destroy();
            return;
          }
          const bodyStart = headerEnd + 4;
          if (buffer.length < bodyStart + length) break;
          parts.push({ headers, body: Buffer.from(buffer.subarray(bodyStart, bodyStart + length)),
                       receivedMs: unixNowMs() });
          buffer = buffer.subarray(bodyStart + length);
        }
        if (parts.length >= count) {
          clearTimeout(timer);
          request.destroy();
          resolve({ responseHeaders, parts });
        }
      });
    });
    const timer = setTimeout(() => {
      request.destroy();
      reject(new Error(`only ${parts.length} of ${count} parts within ${timeoutMs} ms`));
    }, timeoutMs);
    request.on('error', (error) => {
      if (parts.length < count) { clearTimeout(timer); reject(error); }
    });
  });
}

// The p-th percentile (0..100) of numbers, nearest rank.
export function percentile(values, p) {
  const sorted = [...values].sort((a, b) => a - b);
  const rank = Math.min(sorted.length - 1, Math.max(0, Math.ceil((p / 100) * sorted.length) - 1));
  return sorted[rank];
}

// One JSON API request with an optional bearer token and JSON body: { status, contentType,
// text, body } (body parsed, null when empty).
export async function apiCall(baseUrl, method, route, { token, body } = {}) {
  const headers = {};
  if (token) headers.authorization = `Bearer ${token}`;
  if (body !== undefined) headers['content-type'] = 'application/json';
  const response = await fetch(`${baseUrl}${route}`, {
    method, headers, body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await response.text();
  return { status: response.status, contentType: response.headers.get('content-type'), text,
           body: text ? JSON.parse(text) : null };
}

// Reads `read()` (a status, say) until `predicate` holds; resolves { status, atMs } at the first
// read that holds, else fails naming `what` and `describe(last)`.
export async function pollUntil(read, predicate, what,
                                { timeoutMs = 30000, intervalMs = 50, describe = JSON.stringify } = {}) {
  const deadline = Date.now() + timeoutMs;
  let last;
  while (Date.now() < deadline) {
    last = await read();
    if (predicate(last)) return { status: last, atMs: Date.now() };
    await new Promise((resolve) => setTimeout(resolve, intervalMs));
  }
  throw new Error(`${what}: not within ${timeoutMs} ms; last ${describe(last)}`);
}

// The dive at a quarter of the size: the same scene and calibration scaled, rendered in < 1 s.
// Edits a parsed config/synthetic-dive.json in place.
export function smallDive(config) {
  const rig = config.rig;
  rig.image_width_px /= 4;
  rig.image_height_px /= 4;
  for (const camera of [rig.left, rig.right])
    for (const key of ['fx_px', 'fy_px', 'cx_px', 'cy_px']) camera[key] /= 4;
  config.matcher.elas.disp_max = 63;
  config.matcher.sgbm.disp_max = 63;
}
