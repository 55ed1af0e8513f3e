// The top bar's menus: the named layouts as buttons, "Windows" (the eight, checked when open),
// "Layout" (reset, save on the server, the saved ones to load or delete; changes only for the
// pilot, with the reason shown otherwise), and the key help.

import {byId, make, setText} from '../dom.js';

import {LAYOUT_NAMES, NAMED_LAYOUTS, savedNameFromInput, WINDOWS} from './layouts.js';

/** A button that opens a list below it; Escape or a click elsewhere closes it. */
function dropdown(button, list, onOpen = () => {}) {
  const set = (open) => {
    list.hidden = !open;
    button.setAttribute('aria-expanded', String(open));
    if (open) onOpen();
  };
  button.addEventListener('click', () => set(list.hidden));
  document.addEventListener('click', (event) => {
    if (!list.hidden && !button.contains(event.target) && !list.contains(event.target)) set(false);
  });
  list.addEventListener('keydown', (event) => {
    if (event.key === 'Escape') {
      set(false);
      button.focus();
    }
  });
  return set;
}

export function mountMenus({ctx, dock, layouts}) {
  // ---- named layouts ----
  const nav = byId('layouts');
  const layoutButtons = LAYOUT_NAMES.map((name) => {
    const {title, key, description} = NAMED_LAYOUTS[name];
    const button = make('button', 'layout-button', title);
    button.type = 'button';
    button.dataset.layoutName = name;
    button.title = `${description} (key ${key})`;
    button.setAttribute('aria-keyshortcuts', key);
    button.addEventListener('click', () => layouts.show(name, {gesture: true}));
    nav.append(button);
    return button;
  });
  byId('fine-exit').addEventListener('click', () => layouts.show('control', {gesture: true}));

  // ---- Windows ----
  const windowsList = byId('windows-list');
  const windowItems = WINDOWS.map(({id, title}) => {
    const item = make('li');
    item.setAttribute('role', 'none');
    const button = make('button', 'menu-item', title);
    button.type = 'button';
    button.setAttribute('role', 'menuitemcheckbox');
    button.dataset.windowToggle = id;
    button.addEventListener('click', () => {
      if (dock.isOpen(id))
        dock.close(id);
      else
        dock.open(id);
      drawMenus();
    });
    item.append(button);
    windowsList.append(item);
    return button;
  });
  dropdown(byId('windows-button'), windowsList, drawMenus);

  // ---- Layout: reset, save, saved ----
  const layoutList = byId('layout-list');
  const saveForm = byId('layout-save-form');
  const saveName = byId('layout-save-name');
  const saveSubmit = byId('layout-save-submit');
  const saveReason = byId('layout-save-reason');
  const savedList = byId('layout-saved');
  byId('layout-reset').addEventListener('click', () => {
    layouts.reset();
    ctx.notify(`Layout ${layouts.current} reset to its default.`, 'ok');
  });
  saveForm.addEventListener('submit', async (event) => {
    event.preventDefault();
    const input = savedNameFromInput(saveName.value);
    if (input.error) {
      setText(saveReason, input.error);
      saveName.focus();
      return;
    }
    saveSubmit.disabled = true;
    const saved = await layouts.saveAs(input.name);
    saveSubmit.disabled = !ctx.session.canWrite;
    if (saved) {
      saveName.value = '';
      setText(saveReason, '');
      refreshSaved();
    }
  });
  dropdown(byId('layout-button'), layoutList, refreshSaved);

  let listEpoch = 0;
  async function refreshSaved() {
    const epoch = ++listEpoch;
    const listed = await layouts.list();
    if (epoch !== listEpoch) return;
    savedList.replaceChildren();
    if (listed.error) {
      savedList.append(make('li', 'layout-saved-none', `cannot list them: ${listed.error}`));
      return;
    }
    if (listed.layouts.length === 0) savedList.append(make('li', 'layout-saved-none', 'none yet'));
    for (const {name, saved_unix_s: savedS} of listed.layouts) {
      const item = make('li', 'layout-saved-item');
      const load = make('button', 'layout-load', name);
      load.type = 'button';
      load.dataset.savedLayout = name;
      load.setAttribute('aria-label', `Load layout ${name}`);
      if (Number.isFinite(savedS)) load.title = `saved ${new Date(savedS * 1000).toLocaleString()}`;
      load.addEventListener('click', () => layouts.loadSaved(name));
      const remove = make('button', 'layout-delete', 'Delete');
      remove.type = 'button';
      remove.dataset.deleteLayout = name;
      remove.setAttribute('aria-label', `Delete layout ${name}`);
      remove.disabled = !ctx.session.canWrite;
      if (!ctx.session.canWrite) remove.title = ctx.session.readOnlyReason ?? '';
      remove.addEventListener('click', async () => {
        if (await layouts.deleteSaved(name)) refreshSaved();
      });
      item.append(load, remove);
      savedList.append(item);
    }
  }

  function drawSession() {
    const {canWrite, readOnlyReason} = ctx.session;
    saveName.disabled = !canWrite;
    saveSubmit.disabled = !canWrite;
    setText(saveReason, canWrite ? '' : `Saving needs the pilot: ${readOnlyReason ?? ''}`);
    for (const button of savedList.querySelectorAll('.layout-delete')) {
      button.disabled = !canWrite;
      button.title = canWrite ? '' : readOnlyReason ?? '';
    }
  }

  function drawMenus() {
    const shown = document.body.dataset.layout;
    for (const button of layoutButtons)
      button.setAttribute('aria-pressed', String(button.dataset.layoutName === shown));
    for (const button of windowItems)
      button.setAttribute('aria-checked', String(dock.isOpen(button.dataset.windowToggle)));
  }

  // ---- help ----
  const help = byId('help');
  const helpKeys = byId('help-keys');
  function showHelp() {
    helpKeys.replaceChildren();
    for (const {key, description} of ctx.keys.list()) {
      const row = make('tr');
      const keyCell = make('th', '', '');
      keyCell.scope = 'row';
      keyCell.append(make('kbd', '', key));
      row.append(keyCell, make('td', '', description));
      helpKeys.append(row);
    }
    if (!help.open) help.showModal();
  }
  byId('help-button').addEventListener('click', showHelp);

  ctx.on('session', drawSession);
  drawSession();
  drawMenus();
  return {drawMenus, showHelp};
}
