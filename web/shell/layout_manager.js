// Which layout is shown and how it is kept: each named layout as this browser's user arranged
// it (localStorage, keyed by the layout's name, saved on every change), "Reset layout" back to
// its default, layouts saved on the server (api/v1/layouts) by the pilot and loaded anywhere,
// and the fine layout's full screen.

import {checkLayoutDocument, CURRENT_KEY, DEFAULT_LAYOUT, isNamedLayout, layoutDocument, NAMED_LAYOUTS, startLayout, storageKey} from './layouts.js';

const SAVE_DELAY_MS = 250;
export const LAYOUTS_PATH = 'api/v1/layouts';

export class LayoutManager {
  /**
   * @param {object} o
   * @param {import('./dock.js').Dock} o.dock
   * @param {object} o.ctx
   * @param {Storage|null} o.storage
   * @param {() => void} o.onShown  the layout or its windows changed (menus redraw)
   */
  constructor({dock, ctx, storage, onShown}) {
    Object.assign(this, {dock, ctx, storage, onShown});
    this.current = DEFAULT_LAYOUT;
    this.saved = false;  // the current one is a server-saved layout
    this.saveTimer = null;
    this.enteredFullscreen = false;
  }

  /** The arrangement changed by the user: keep it (debounced: a drag fires many changes). */
  changed() {
    clearTimeout(this.saveTimer);
    this.saveTimer = setTimeout(() => this.keep(), SAVE_DELAY_MS);
    this.onShown();
  }

  keep() {
    clearTimeout(this.saveTimer);
    this.write(storageKey(this.current), JSON.stringify(layoutDocument(this.dock.toJSON())));
  }

  /** The first layout: ?layout=, else the last one shown here, else control. */
  async start(search) {
    const chosen = startLayout(search, this.read(CURRENT_KEY));
    if (chosen.error) this.ctx.notify(`Layout: ${chosen.error}; showing ${chosen.name}.`, 'warning');
    if (chosen.saved) {
      const loaded = await this.loadSaved(chosen.name, {fromUrl: new URLSearchParams(search).has('layout')});
      if (loaded) return;
      this.show(DEFAULT_LAYOUT);
      return;
    }
    this.show(chosen.name);
  }

  /**
   * Shows a named layout: as this browser kept it, else its default. `gesture`: called from a
   * key press or click, so the fine layout may ask for full screen.
   */
  show(name, {gesture = false} = {}) {
    if (!isNamedLayout(name)) throw new Error(`layout "${name}" is not one of the named layouts`);
    if (this.dock.openWindows().length > 0) this.keep();
    let shown = false;
    const kept = this.readJson(storageKey(name));
    // Every window closed and then reloaded: the default is the way back, nothing to report.
    const empty = kept?.dock?.panels && Object.keys(kept.dock.panels).length === 0;
    if (kept !== null && !empty) {
      const result = this.dock.restore(kept);
      if (result.ok)
        shown = true;
      else
        this.ctx.notify(`The ${name} layout kept here could not be shown (${result.error}); ` +
            'showing its default.', 'warning');
    }
    if (!shown) this.dock.build(name);
    this.setCurrent(name, false, gesture);
  }

  /** Forgets this browser's arrangement of the current layout and shows its default. */
  reset() {
    this.remove(storageKey(this.current));
    if (isNamedLayout(this.current)) {
      this.dock.build(this.current);
      this.keep();
    } else {
      this.show(DEFAULT_LAYOUT);
    }
    this.onShown();
  }

  setCurrent(name, saved, gesture) {
    this.current = name;
    this.saved = saved;
    this.write(CURRENT_KEY, name);
    document.body.dataset.layout = saved ? 'saved' : name;
    // The address says what is shown, so a reload (or a copied link) shows the same.
    const url = new URL(location.href);
    if (url.searchParams.get('layout') !== name) {
      url.searchParams.set('layout', name);
      history.replaceState(history.state, '', url);
    }
    this.fullscreen(name === 'fine', gesture);
    this.onShown();
  }

  fullscreen(wanted, gesture) {
    if (wanted && gesture && !document.fullscreenElement &&
        document.documentElement.requestFullscreen) {
      document.documentElement.requestFullscreen()
          .then(() => {
            this.enteredFullscreen = true;
          })
          .catch(() => {
            // Refused (no gesture after all, or a policy): the overlay still fills the page.
          });
    } else if (!wanted && this.enteredFullscreen && document.fullscreenElement) {
      this.enteredFullscreen = false;
      document.exitFullscreen().catch(() => {});
    }
  }

  /** The f key: full screen on or off, whatever the layout. */
  toggleFullscreen() {
    if (document.fullscreenElement) {
      this.enteredFullscreen = false;
      document.exitFullscreen().catch(() => {});
    } else if (document.documentElement.requestFullscreen) {
      document.documentElement.requestFullscreen()
          .then(() => {
            this.enteredFullscreen = true;
          })
          .catch((error) => this.ctx.notify(`Full screen refused: ${error.message}`, 'warning'));
    }
  }

  // ---- layouts on the server ----

  /** [{name, saved_unix_s}] or null (with a toast) when the server cannot list them. */
  async list() {
    const answer = await this.ctx.api.request('GET', LAYOUTS_PATH);
    if (!answer.ok) return {error: failureText(answer)};
    const layouts = Array.isArray(answer.body?.layouts) ? answer.body.layouts : [];
    return {layouts: layouts.filter((l) => typeof l?.name === 'string')};
  }

  async saveAs(name) {
    const doc = layoutDocument(this.dock.toJSON());
    const answer = await this.ctx.api.request('PUT', `${LAYOUTS_PATH}/${encodeURIComponent(name)}`, doc);
    if (!answer.ok) {
      this.ctx.notify(`Layout "${name}" not saved: ${failureText(answer)}`, 'error');
      return false;
    }
    this.ctx.notify(`Layout "${name}" saved on the server.`, 'ok');
    return true;
  }

  /** Loads a server-saved layout; false (with a toast) when it cannot, the old one still shown. */
  async loadSaved(name, {fromUrl = false} = {}) {
    const answer = await this.ctx.api.request('GET', `${LAYOUTS_PATH}/${encodeURIComponent(name)}`);
    let doc = answer.ok ? answer.body : null;
    let why = answer.ok ? null : failureText(answer);
    if (!answer.ok && !fromUrl) {
      // Shown here before: the copy this browser kept, if the server cannot give it now.
      doc = this.readJson(storageKey(name));
      if (doc) why = null;
    }
    if (doc === null) {
      this.ctx.notify(`Layout "${name}" not loaded: ${why ?? 'nothing kept'}`, 'error');
      return false;
    }
    const checked = checkLayoutDocument(doc);
    if (checked.error) {
      this.ctx.notify(`Layout "${name}" not loaded: ${checked.error}`, 'error');
      return false;
    }
    if (this.dock.openWindows().length > 0) this.keep();
    const result = this.dock.restore(doc);
    if (!result.ok) {
      this.ctx.notify(`Layout "${name}" not loaded: ${result.error}`, 'error');
      return false;
    }
    this.setCurrent(name, true, false);
    this.keep();
    return true;
  }

  async deleteSaved(name) {
    const answer =
        await this.ctx.api.request('DELETE', `${LAYOUTS_PATH}/${encodeURIComponent(name)}`);
    if (!answer.ok) {
      this.ctx.notify(`Layout "${name}" not deleted: ${failureText(answer)}`, 'error');
      return false;
    }
    this.remove(storageKey(name));
    this.ctx.notify(`Layout "${name}" deleted from the server.`, 'ok');
    return true;
  }

  // ---- storage that may refuse ----
  read(key) {
    try {
      return this.storage?.getItem(key) ?? null;
    } catch {
      return null;
    }
  }
  readJson(key) {
    const text = this.read(key);
    if (text === null) return null;
    try {
      return JSON.parse(text);
    } catch {
      return null;
    }
  }
  write(key, value) {
    try {
      this.storage?.setItem(key, value);
    } catch {
      // Full or refused: the layout still works, it is just not kept.
    }
  }
  remove(key) {
    try {
      this.storage?.removeItem(key);
    } catch {
      // As write().
    }
  }
}

function failureText(answer) {
  if (answer.error) return answer.error;
  if (answer.status === 404 && !answer.problem?.code)
    return 'this server keeps no layouts (HTTP 404)';
  return `${answer.problem?.message ?? 'refused'} (HTTP ${answer.status})`;
}

export {NAMED_LAYOUTS};
