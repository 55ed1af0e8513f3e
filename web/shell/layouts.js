// The dashboard's windows and named layouts, and what a kept or saved layout must look like.
// Pure (no DOM, no dockview): the dock (dock.js) turns these steps into addPanel calls.

/** The nine windows in menu order; the title is the tab's until the module names its own.
 * calibrate is in no named layout: it is opened from the window menu when calibrating. */
export const WINDOWS = Object.freeze([
  {id: 'overlay', title: 'Overlay'},
  {id: 'left', title: 'Left camera'},
  {id: 'right', title: 'Right camera'},
  {id: 'distance', title: 'Distance image'},
  {id: 'cloud', title: 'Point cloud'},
  {id: 'params', title: 'Parameters'},
  {id: 'status', title: 'Status'},
  {id: 'joints', title: 'Joints'},
  {id: 'calibrate', title: 'Calibrate'},
]);
export const WINDOW_IDS = Object.freeze(WINDOWS.map((w) => w.id));

export function windowTitle(id) {
  return WINDOWS.find((w) => w.id === id)?.title ?? id;
}

/**
 * The named layouts as addPanel steps: {id, position?: {referencePanel, direction}, size?:
 * {width | height} as a fraction of the dock}. control = overlay + cloud + params; approach =
 * left + distance + cloud; fine = the overlay alone (full screen, no dock chrome).
 */
export const NAMED_LAYOUTS = Object.freeze({
  control: {
    key: '1',
    title: 'Control',
    description: 'overlay, point cloud and parameters',
    steps: [
      {id: 'overlay'},
      {id: 'cloud', position: {referencePanel: 'overlay', direction: 'right'}, size: {width: 0.4}},
      {id: 'params', position: {referencePanel: 'cloud', direction: 'below'}, size: {height: 0.5}},
    ],
  },
  approach: {
    key: '2',
    title: 'Approach',
    description: 'left camera, distance image and point cloud',
    steps: [
      {id: 'left'},
      {id: 'distance', position: {referencePanel: 'left', direction: 'right'}, size: {width: 0.5}},
      {id: 'cloud', position: {referencePanel: 'distance', direction: 'below'}, size: {height: 0.5}},
    ],
  },
  fine: {
    key: '3',
    title: 'Fine',
    description: 'the overlay alone, full screen',
    steps: [{id: 'overlay'}],
  },
});
export const LAYOUT_NAMES = Object.freeze(Object.keys(NAMED_LAYOUTS));
export const DEFAULT_LAYOUT = 'control';

export const STORAGE_PREFIX = 'rovdepth.layout.';
export const CURRENT_KEY = 'rovdepth.layout-current';
export const LAYOUT_DOCUMENT_VERSION = 1;
/** As the server's preset names: what a saved layout may be called. */
export const SAVED_NAME_PATTERN = /^[A-Za-z0-9._-]{1,64}$/;
export const MAX_LAYOUT_BYTES = 64 * 1024;

export function isNamedLayout(name) {
  return Object.hasOwn(NAMED_LAYOUTS, name);
}

/** localStorage key of a layout's arrangement in this browser (named or server-saved). */
export function storageKey(name) {
  return isNamedLayout(name) ? `${STORAGE_PREFIX}${name}` : `${STORAGE_PREFIX}saved:${name}`;
}

/**
 * Which layout to show at start: ?layout= (a named one, or a saved name to load from the
 * server), else the one this browser showed last, else control. {name, saved: bool, error?}.
 */
export function startLayout(search, storedCurrent) {
  const asked = new URLSearchParams(search).get('layout');
  if (asked !== null && asked !== '') {
    if (isNamedLayout(asked)) return {name: asked, saved: false};
    if (SAVED_NAME_PATTERN.test(asked)) return {name: asked, saved: true};
    return {
      name: DEFAULT_LAYOUT,
      saved: false,
      error: `?layout=${asked.slice(0, 40)} is neither ${LAYOUT_NAMES.join(', ')} nor a ` +
          'saved layout name (letters, digits and . _ -; at most 64)',
    };
  }
  if (typeof storedCurrent === 'string' && storedCurrent !== '') {
    if (isNamedLayout(storedCurrent)) return {name: storedCurrent, saved: false};
    if (SAVED_NAME_PATTERN.test(storedCurrent)) return {name: storedCurrent, saved: true};
  }
  return {name: DEFAULT_LAYOUT, saved: false};
}

/** The name a user typed for "Save layout as…": {name} or {error} naming what is expected. */
export function savedNameFromInput(text) {
  const name = String(text ?? '').trim();
  if (name === '') return {error: 'Type a name for the layout.'};
  if (name.length > 64) return {error: `The name has ${name.length} characters; at most 64.`};
  if (!SAVED_NAME_PATTERN.test(name))
    return {
      error: 'A layout name has only letters, digits and . _ - (no spaces), as the server ' +
          'keeps it',
    };
  return {name};
}

/** The document kept in localStorage and PUT to the server: {version: 1, dock}. */
export function layoutDocument(dock) {
  return {version: LAYOUT_DOCUMENT_VERSION, dock};
}

/**
 * Checks a kept or loaded layout document before the dock is cleared for it. {dock} when it is
 * dockview's toJSON() of known windows, else {error} saying what is wrong.
 */
export function checkLayoutDocument(doc) {
  if (!doc || typeof doc !== 'object' || Array.isArray(doc))
    return {error: 'the layout is not a JSON object'};
  if (doc.version !== LAYOUT_DOCUMENT_VERSION)
    return {error: `layout version ${JSON.stringify(doc.version)}; expected 1`};
  const dock = doc.dock;
  if (!dock || typeof dock !== 'object' || Array.isArray(dock))
    return {error: 'the layout has no "dock" object'};
  if (!dock.grid || typeof dock.grid !== 'object' || !dock.grid.root)
    return {error: 'the layout\'s dock has no grid (expected dockview\'s toJSON())'};
  if (!dock.panels || typeof dock.panels !== 'object')
    return {error: 'the layout\'s dock has no panels'};
  const ids = Object.keys(dock.panels);
  if (ids.length === 0) return {error: 'the layout has no windows'};
  const unknown = ids.filter((id) => !WINDOW_IDS.includes(dock.panels[id]?.contentComponent));
  if (unknown.length > 0)
    return {
      error: `the layout has windows this page does not know (${unknown.join(', ')}); ` +
          `expected ${WINDOW_IDS.join(', ')}`,
    };
  return {dock};
}

/** The windows a dock's toJSON() shows, in WINDOWS order. */
export function windowsOf(dock) {
  const shown = new Set(Object.values(dock?.panels ?? {}).map((p) => p.contentComponent));
  return WINDOW_IDS.filter((id) => shown.has(id));
}
