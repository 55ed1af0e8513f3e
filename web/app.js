// The dashboard's composition root: builds ctx (lib/context.js), the dock and its layouts, the
// top bar, the alert strip and the sign-in, registers the shell's keys, and starts everything.
// Each piece lives in its own module under shell/ and lib/; nothing here decides anything.

import {createContext} from './lib/context.js';
import {mountAlerts} from './shell/alerts.js';
import {Dock} from './shell/dock.js';
import {LayoutManager} from './shell/layout_manager.js';
import {LAYOUT_NAMES, NAMED_LAYOUTS} from './shell/layouts.js';
import {mountMenus} from './shell/menus.js';
import {mountSignIn} from './shell/signin.js';
import {mountTopbar} from './shell/topbar.js';

function browserStorage() {
  try {
    return window.localStorage;
  } catch {
    return null;
  }
}

const storage = browserStorage();
const ctx = createContext({location, storage});
// For tests and the console: the page's one context.
window.rovdepth = {ctx};

let menus = null;
let layouts = null;
const dock = new Dock(document.getElementById('dock'), ctx, () => layouts?.changed());
layouts = new LayoutManager({dock, ctx, storage, onShown: () => menus?.drawMenus()});
window.rovdepth.dock = dock;
window.rovdepth.layouts = layouts;

mountAlerts(ctx);
mountTopbar(ctx);
mountSignIn(ctx);
menus = mountMenus({ctx, dock, layouts});

for (const name of LAYOUT_NAMES) {
  const {key, title} = NAMED_LAYOUTS[name];
  ctx.keys.register(key, `${title} layout: ${NAMED_LAYOUTS[name].description}`,
                    () => layouts.show(name, {gesture: true}));
}
ctx.keys.register('f', 'Full screen on or off', () => layouts.toggleFullscreen());
ctx.keys.register('?', 'This list of keys', () => menus.showHelp());
document.addEventListener('keydown', (event) => {
  if (ctx.keys.dispatch(event)) event.preventDefault();
});

ctx.start();
layouts.start(location.search);
