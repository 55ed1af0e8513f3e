// The one way windows talk REST to the server: relative paths, JSON both ways, the server's
// error envelope unpacked, and every byte counted into the meter as 'api'. Never throws: a
// request that got no answer resolves with {ok: false, error}.

export class Api {
  /**
   * @param {object} o
   * @param {import('./meter.js').Meter} o.meter
   * @param {typeof fetch} [o.fetch]
   * @param {string} [o.base]  what paths are relative to (the page's folder)
   * @param {number} [o.timeoutMs]
   * @param {(status: number) => void} [o.onAnswer]  sees every HTTP status (401 → sign in)
   */
  constructor({meter, fetch: fetchFn = (...a) => globalThis.fetch(...a), base = undefined,
               timeoutMs = 8000, onAnswer = () => {}}) {
    Object.assign(this, {meter, fetchFn, base, timeoutMs, onAnswer});
  }

  /** @returns {Promise<{ok, status, body, problem, error, headers}>} */
  async request(method, path, body = null, {contentType = 'application/json'} = {}) {
    if (typeof path !== 'string' || path.startsWith('/') || /^[a-z]+:/i.test(path))
      return failed(`api: path "${path}" must be relative, e.g. "api/v1/params"`);
    const init = {method, cache: 'no-store', headers: {}};
    if (body !== null && body !== undefined) {
      init.body = typeof body === 'string' ? body : JSON.stringify(body);
      init.headers['Content-Type'] = contentType;
      this.meter.add('api', init.body.length);
    }
    const controller = new AbortController();
    init.signal = controller.signal;
    const timer = setTimeout(() => controller.abort(), this.timeoutMs);
    const url = this.base ? new URL(path, this.base).href : path;
    try {
      const response = await this.fetchFn(url, init);
      const text = method === 'HEAD' ? '' : await response.text();
      this.meter.add('api', text.length + 200);  // + the headers, roughly
      let parsed = null;
      if (text !== '') {
        try {
          parsed = JSON.parse(text);
        } catch {
          parsed = null;
        }
      }
      this.onAnswer(response.status);
      return {
        ok: response.ok,
        status: response.status,
        body: parsed,
        problem: response.ok ? null : (parsed?.error ?? {message: `HTTP ${response.status}`}),
        error: null,
        headers: response.headers,
      };
    } catch (error) {
      return failed(
          controller.signal.aborted ? `no answer within ${this.timeoutMs} ms` :
                                      `server not reachable (${error.message})`);
    } finally {
      clearTimeout(timer);
    }
  }
}

function failed(error) {
  return {ok: false, status: 0, body: null, problem: null, error, headers: null};
}

/** One line for a toast: "Refused: an observer may read but not change anything (403)". */
export function describeFailure(answer) {
  if (answer.error) return `Failed: ${answer.error}`;
  const message = answer.problem?.message ?? `HTTP ${answer.status}`;
  return `Refused: ${message} (${answer.status})`;
}
