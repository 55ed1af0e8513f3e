// The alert strip under the top bar, outside the dock so it is seen in every layout: the worst
// problem large, the others listed below it, and a screen-reader announcement when the set of
// problems changes (not every time an age in them ticks).

import {byId, make, setAttr, setClass, setText} from '../dom.js';
import {Level} from '../safety.js';

export function mountAlerts(ctx) {
  const strip = byId('alerts');
  const title = byId('alert-title');
  const detail = byId('alert-detail');
  const more = byId('alert-more');
  const announce = byId('alert-announce');
  let announcedKey = '';

  return ctx.on('safety', (safety) => {
    const [first, ...rest] = safety.banners;
    setText(title, safety.title);
    setText(detail, safety.detail);
    setAttr(strip, 'data-level', first ? first.level : Level.OK);
    setAttr(document.body, 'data-level', safety.level);
    setClass(document.body, 'untrusted', !safety.trusted);
    const lines = rest.map((b) => `${b.title} — ${b.detail}`);
    const items = more.children;
    while (items.length > lines.length) items[items.length - 1].remove();
    lines.forEach((line, i) => {
      if (i >= items.length) more.append(make('li'));
      setText(items[i], line);
      setAttr(items[i], 'data-level', rest[i].level);
    });
    const key = safety.banners.map((b) => b.title).join('|');
    if (key !== announcedKey) {
      announcedKey = key;
      setText(
          announce,
          first ? safety.banners.map((b) => `${b.title}: ${b.detail}`).join('. ') : 'Live.');
    }
  });
}
