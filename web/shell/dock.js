// The dock: dockview-core laid over <main id="dock">, one panel per window, each panel's content
// the element handed to the window module's mountWindow(root, ctx). A window whose module is
// missing (or fails to load or mount) shows a "not available" panel instead, so one broken
// window never takes the dashboard down with it.

import {createDockview, themeDark} from 'dockview-core';

import {checkLayoutDocument, NAMED_LAYOUTS, WINDOW_IDS, windowTitle} from './layouts.js';

const modules = new Map();  // id → Promise of the window module

function loadWindowModule(id) {
  if (!modules.has(id)) {
    const promise = import(`../windows/${id}.js`);
    // A failed load is not remembered: the file may arrive later (reopen tries again).
    promise.catch(() => modules.delete(id));
    modules.set(id, promise);
  }
  return modules.get(id);
}

/** dockview's content renderer of one window. */
class WindowPanel {
  constructor(id, ctx) {
    this.id = id;
    this.ctx = ctx;
    this.element = document.createElement('div');
    this.element.className = 'window';
    this.element.dataset.window = id;
    // A region of its own, reachable by keyboard (a window that scrolls must be scrollable
    // without a mouse).
    this.element.tabIndex = 0;
    this.element.setAttribute('role', 'region');
    this.element.setAttribute('aria-label', windowTitle(id));
    this.handle = null;
    this.disposed = false;
  }

  init(parameters) {
    this.api = parameters.api;
    if (!WINDOW_IDS.includes(this.id)) {
      this.unavailable(`"${this.id}" is not one of the dashboard's windows`);
      return;
    }
    loadWindowModule(this.id).then(
        (module) => this.mount(module),
        (error) => this.unavailable(`web/windows/${this.id}.js could not be loaded (${
            error?.message ?? error})`));
  }

  mount(module) {
    if (this.disposed) return;
    if (typeof module.mountWindow !== 'function') {
      this.unavailable(`web/windows/${this.id}.js exports no mountWindow(root, ctx)`);
      return;
    }
    try {
      this.handle = module.mountWindow(this.element, this.ctx) ?? null;
      if (module.WINDOW?.title && this.api) {
        this.api.setTitle(module.WINDOW.title);
        this.element.setAttribute('aria-label', module.WINDOW.title);
      }
    } catch (error) {
      console.error(`window ${this.id}: mountWindow failed`, error);
      this.element.replaceChildren();
      this.unavailable(`its mountWindow failed: ${error?.message ?? error}`);
    }
  }

  unavailable(reason) {
    if (this.disposed) return;
    const box = document.createElement('div');
    box.className = 'window-unavailable';
    const title = document.createElement('p');
    title.className = 'window-unavailable-title';
    title.textContent = `${windowTitle(this.id)}: not available`;
    const detail = document.createElement('p');
    detail.textContent = reason;
    box.append(title, detail);
    this.element.replaceChildren(box);
    this.element.dataset.unavailable = 'true';
  }

  layout() {
    try {
      this.handle?.resized?.();
    } catch (error) {
      console.error(`window ${this.id}: resized() failed`, error);
    }
  }

  dispose() {
    this.disposed = true;
    try {
      this.handle?.dispose?.();
    } catch (error) {
      console.error(`window ${this.id}: dispose() failed`, error);
    }
    this.handle = null;
  }
}

/**
 * A tab that is only its title: dockview's default tab nests its close control inside the
 * role="tab" element, which assistive technology cannot tell apart. The close button sits in
 * the group's header instead (CloseAction).
 */
class WindowTab {
  constructor() {
    this.element = document.createElement('div');
    this.element.className = 'window-tab';
    this.offs = [];
  }
  init({api, title}) {
    this.element.textContent = title ?? '';
    const sub = api.onDidTitleChange((event) => {
      this.element.textContent = event.title;
    });
    this.offs.push(() => sub.dispose());
  }
  dispose() {
    this.offs.forEach((off) => off());
  }
}

/** The group header's button that closes the group's active window. */
class CloseAction {
  constructor() {
    this.element = document.createElement('div');
    this.element.className = 'window-actions';
    this.button = document.createElement('button');
    this.button.type = 'button';
    this.button.className = 'window-close';
    this.button.textContent = '×';
    this.element.append(this.button);
    this.subs = [];
  }
  init({group}) {
    const update = () => {
      const panel = group.activePanel;
      this.button.hidden = !panel;
      const title = panel?.title ?? panel?.id ?? '';
      this.button.setAttribute('aria-label', `Close ${title}`);
      this.button.title = `Close ${title} (reopen it from the Windows menu)`;
      this.button.dataset.closes = panel?.id ?? '';
    };
    this.button.addEventListener('click', () => group.activePanel?.api.close());
    this.subs.push(group.api.onDidActivePanelChange(update));
    if (group.api.onDidTitleChange) this.subs.push(group.api.onDidTitleChange(update));
    update();
    // A title set later (the module's own) shows up with the next change; ask again shortly.
    this.timer = setTimeout(update, 1000);
  }
  dispose() {
    clearTimeout(this.timer);
    this.subs.forEach((sub) => sub.dispose());
  }
}

/** What an empty dock says: every window closed is a state to get out of, not a blank page. */
class EmptyDock {
  constructor() {
    this.element = document.createElement('div');
    this.element.className = 'dock-empty';
    this.element.textContent =
        'No window is open: open one from the Windows menu, or press 1, 2 or 3 for a layout.';
  }
  init() {}
}

export class Dock {
  /**
   * @param {HTMLElement} element  the dock's container
   * @param {object} ctx
   * @param {() => void} onChange  the arrangement changed (moved, resized, closed, opened)
   */
  constructor(element, ctx, onChange) {
    this.ctx = ctx;
    this.applying = false;
    this.api = createDockview(element, {
      theme: themeDark,
      createComponent: ({id, name}) => new WindowPanel(name ?? id, ctx),
      defaultTabComponent: 'window-tab',
      createTabComponent: () => new WindowTab(),
      createRightHeaderActionComponent: () => new CloseAction(),
      createWatermarkComponent: () => new EmptyDock(),
    });
    this.api.onDidLayoutChange(() => {
      if (!this.applying) onChange();
    });
  }

  /** The windows now in the dock. */
  openWindows() {
    return this.api.panels.map((panel) => panel.id);
  }

  isOpen(id) {
    return this.api.getPanel(id) !== undefined;
  }

  /** Opens a closed window beside the others (a tab of the active group when nothing else). */
  open(id) {
    if (this.isOpen(id)) {
      this.api.getPanel(id).api.setActive();
      return;
    }
    const options = {id, component: id, title: windowTitle(id)};
    if (this.api.panels.length > 0) options.position = {direction: 'right'};
    this.api.addPanel(options);
  }

  close(id) {
    this.api.getPanel(id)?.api.close();
  }

  toJSON() {
    return this.api.toJSON();
  }

  /** Builds a named layout's default arrangement. */
  build(name) {
    const layout = NAMED_LAYOUTS[name];
    this.quietly(() => {
      this.api.clear();
      const {width, height} = this.api;
      for (const step of layout.steps) {
        const options = {id: step.id, component: step.id, title: windowTitle(step.id)};
        if (step.position) options.position = step.position;
        if (step.size?.width) options.initialWidth = Math.round(width * step.size.width);
        if (step.size?.height) options.initialHeight = Math.round(height * step.size.height);
        this.api.addPanel(options);
      }
    });
  }

  /**
   * Shows a kept or loaded layout document. {ok: true} or {ok: false, error}; a document the dock
   * refuses leaves the arrangement shown before.
   */
  restore(doc) {
    const checked = checkLayoutDocument(doc);
    if (checked.error) return {ok: false, error: checked.error};
    const before = this.api.toJSON();
    let error = null;
    this.quietly(() => {
      try {
        this.api.fromJSON(checked.dock);
      } catch (e) {
        error = `the dock could not show it (${e?.message ?? e})`;
        try {
          this.api.fromJSON(before);
        } catch {
          this.api.clear();
        }
      }
    });
    return error ? {ok: false, error} : {ok: true};
  }

  quietly(fn) {
    this.applying = true;
    try {
      fn();
    } finally {
      this.applying = false;
    }
  }
}
