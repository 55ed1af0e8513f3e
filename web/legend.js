// The colour legend: the distance scale of the overlay in the colour map it uses, near to far,
// labelled in millimetres with a cm/m reading, and a marker at the current nearest-surface
// distance. With handles (the overlay window) its two ends are sliders: drag one (or use the
// arrow keys on it) to move the minimum or maximum distance.

import {cssGradient, scalePosition} from './colormap.js';
import {make, setAttr, setClass, setText} from './dom.js';
import {formatMm, formatReadable} from './format.js';
import {dragRange, RANGE_LIMIT_MM, stepRange} from './stream.js';

const TICK_POSITIONS = [0, 0.25, 0.5, 0.75, 1];

export class Legend {
  /** @param {HTMLElement} root  an empty element that the legend fills */
  constructor(root) {
    this.root = root;
    this.key = null;
    this.scale = make('div', 'legend-scale');
    this.bar = make('div', 'legend-bar');
    this.ticks = make('div', 'legend-ticks');
    this.marker = make('div', 'legend-marker');
    this.scale.append(this.bar, this.ticks, this.marker);
    this.mapName = make('p', 'legend-map');
    this.note = make('p', 'legend-note');
    this.warning = make('p', 'legend-warning');
    this.warning.hidden = true;
    root.append(
        make('h2', 'legend-title', 'Distance'), this.scale, this.mapName, this.note, this.warning);
    this.range = null;
    this.handles = null;
    this.drag = null;  // {which, startRange, pointerId} while a handle is dragged
    this.deferred = null;  // the update() that came during a drag, applied on release
  }

  /**
   * Turns the scale's two ends into sliders. onChange(which, patch, final) gets the
   * {min_distance_mm} / {max_distance_mm} merge patch while dragging (final false) and on
   * release or a key (final true).
   */
  enableHandles(onChange) {
    this.onChange = onChange;
    this.handles = {};
    for (const which of ['min', 'max']) {
      const handle = make('div', 'legend-handle');
      handle.dataset.role = which;
      setAttr(handle, 'role', 'slider');
      setAttr(handle, 'tabindex', '0');
      setAttr(handle, 'aria-orientation', 'vertical');
      setAttr(handle, 'aria-label', which === 'min' ? 'Near end of the colour scale (minimum distance)' :
                                                     'Far end of the colour scale (maximum distance)');
      setAttr(handle, 'aria-valuemin', '0');
      setAttr(handle, 'aria-valuemax', String(RANGE_LIMIT_MM));
      handle.append(make('span', 'legend-handle-grip'));
      handle.addEventListener('pointerdown', (event) => this.dragStart(which, event));
      handle.addEventListener('pointermove', (event) => this.dragMove(event));
      handle.addEventListener('pointerup', (event) => this.dragEnd(event, true));
      handle.addEventListener('pointercancel', (event) => this.dragEnd(event, false));
      handle.addEventListener('keydown', (event) => this.key(which, event));
      this.scale.append(handle);
      this.handles[which] = handle;
    }
    this.setHandlesDisabled(null);
  }

  /** null: usable; a sentence: why not (an observer), shown as the handles' description. */
  setHandlesDisabled(reason) {
    if (!this.handles) return;
    this.disabledReason = reason;
    for (const handle of Object.values(this.handles)) {
      setAttr(handle, 'aria-disabled', reason ? 'true' : 'false');
      setAttr(handle, 'title', reason ? `read-only: ${reason}` : 'drag to change the range');
      setAttr(handle, 'tabindex', reason ? '-1' : '0');
    }
  }

  dragStart(which, event) {
    if (this.disabledReason || !this.range || event.button !== 0) return;
    event.preventDefault();
    this.handles[which].setPointerCapture(event.pointerId);
    this.drag = {which, startRange: {...this.range}, pointerId: event.pointerId, patch: null};
    setClass(this.handles[which], 'dragging', true);
  }

  dragMove(event) {
    if (!this.drag || event.pointerId !== this.drag.pointerId) return;
    const box = this.bar.getBoundingClientRect();
    if (!(box.height > 0)) return;
    const t = (event.clientY - box.top) / box.height;
    const patch = dragRange(this.drag.startRange, this.drag.which, t);
    if (JSON.stringify(patch) === JSON.stringify(this.drag.patch)) return;
    this.drag.patch = patch;
    const {minMm, maxMm} = this.drag.startRange;
    const value = Object.values(patch)[0];
    const at = (value - minMm) / (maxMm - minMm);
    // The handle follows the pointer, a little beyond the ends at most; its label says the value.
    this.handles[this.drag.which].style.setProperty('--at', `${(Math.min(1.08, Math.max(-0.08, at)) * 100).toFixed(1)}%`);
    this.handles[this.drag.which].dataset.value = formatMm(value);
    setAttr(this.handles[this.drag.which], 'aria-valuenow', String(value));
    this.onChange?.(this.drag.which, patch, false);
  }

  dragEnd(event, commit) {
    if (!this.drag || event.pointerId !== this.drag.pointerId) return;
    const {which, patch} = this.drag;
    this.drag = null;
    const handle = this.handles[which];
    setClass(handle, 'dragging', false);
    handle.style.removeProperty('--at');
    delete handle.dataset.value;
    if (commit && patch) this.onChange?.(which, patch, true);
    if (this.deferred) {
      const args = this.deferred;
      this.deferred = null;
      this.update(args);
    }
  }

  key(which, event) {
    if (this.disabledReason || !this.range) return;
    const direction = {ArrowUp: 1, ArrowRight: 1, PageUp: 1, ArrowDown: -1, ArrowLeft: -1, PageDown: -1}[event.key];
    if (!direction) return;
    event.preventDefault();
    event.stopPropagation();
    const patch = stepRange(this.range, which, direction);
    if (patch) this.onChange?.(which, patch, true);
  }

  /**
   * Redraws the scale when the range, alpha or colour map change. `map` is what
   * selectColormap() answered: {name, stops, near, far, error}.
   */
  update({minMm, maxMm, alpha, map}) {
    // The scale under a dragged handle stays as it was when the drag began.
    if (this.drag) {
      this.deferred = {minMm, maxMm, alpha, map};
      return;
    }
    const {name, stops, near, far, error} = map;
    const key = JSON.stringify([minMm, maxMm, alpha, name, stops, error]);
    if (key === this.key) return;
    this.key = key;
    const valid = Number.isFinite(minMm) && Number.isFinite(maxMm) && maxMm > minMm;
    this.range = valid ? {minMm, maxMm} : null;
    // Both orientations are prepared; the stylesheet picks one for the viewport.
    this.root.style.setProperty('--legend-gradient-vertical', cssGradient(stops, 'to bottom'));
    this.root.style.setProperty('--legend-gradient-horizontal', cssGradient(stops, 'to right'));
    this.ticks.replaceChildren();
    for (const t of TICK_POSITIONS) {
      const mm = valid ? minMm + t * (maxMm - minMm) : NaN;
      const tick = make('div', 'legend-tick');
      tick.style.setProperty('--at', `${t * 100}%`);
      if (t === 0) tick.dataset.role = 'min';
      if (t === 1) tick.dataset.role = 'max';
      if (t !== 0 && t !== 0.5 && t !== 1) tick.dataset.minor = '';
      const end = t === 0 ? 'near' : t === 1 ? 'far' : '';
      if (end) tick.append(make('span', 'legend-end', end));
      tick.append(
          make('span', 'legend-mm', formatMm(mm)),
          make('span', 'legend-readable', formatReadable(mm)));
      this.ticks.append(tick);
    }
    if (this.handles) {
      // aria-valuenow must be a number: without a range the handles say so in words only.
      for (const [which, mm, end] of [['min', minMm, 'near'], ['max', maxMm, 'far']]) {
        const handle = this.handles[which];
        if (valid)
          setAttr(handle, 'aria-valuenow', String(mm));
        else
          handle.removeAttribute('aria-valuenow');
        setAttr(handle, 'aria-valuetext', valid ? `${end} end ${formatMm(mm)}` : 'range not reported');
      }
    }
    this.root.dataset.colormap = name;
    setAttr(
        this.root, 'aria-label',
        valid ? `Distance colour scale, ${name}: ${near} at ${formatMm(minMm)} or nearer, ${
                    far} at ${formatMm(maxMm)} or farther` :
                'Distance colour scale: range not reported');
    setText(this.mapName, name);
    setText(
        this.note, Number.isFinite(alpha) ? `overlay opacity ${Math.round(alpha * 100)} %` : '');
    this.warning.hidden = !error && valid;
    setText(
        this.warning,
        !valid    ? 'distance range not reported' :
            error ? `${error}: legend may not match the video` :
                    '');
  }

  /** Places the marker at the current distance; hidden when there is no trusted reading. */
  setMarker(distanceMm, trusted) {
    const t = this.range ? scalePosition(distanceMm, this.range.minMm, this.range.maxMm) : NaN;
    const show = trusted && Number.isFinite(t);
    setClass(this.marker, 'visible', show);
    if (!show) return;
    const at = `${(t * 100).toFixed(1)}%`;
    if (this.marker.style.getPropertyValue('--at') !== at)
      this.marker.style.setProperty('--at', at);
  }
}
