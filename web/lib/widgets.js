// The parameter widgets' decisions, without a DOM: which widget each parameter of
// GET api/v1/params/schema gets (the schema annotated by server/config/parameter_registry.cpp
// with x-effect, x-unit and readOnly), the merge patch an entry sends, what the server's 422
// problems say about each widget, and the body of "save current as". Tested under node
// (tests/browser/widgets_logic.test.mjs).

export const Kind = Object.freeze({
  SLIDER: 'slider',  // a bounded number: a range slider and a number entry side by side
  NUMBER: 'number',  // a number entry alone
  SELECT: 'select',  // an enum
  TOGGLE: 'toggle',  // a boolean
  TEXT: 'text',      // a free string (an address)
  READ_ONLY: 'read-only',  // listed with its value, not editable over REST
});

export const Effect = Object.freeze({LIVE: 'live', REBUILD: 'rebuild', RESTART: 'restart'});

// In the order the window shows them. `roots`: the first pointer segments a group holds.
export const GROUPS = Object.freeze([
  {id: 'camera', title: 'Camera', roots: ['source', 'rig', 'rectification']},
  {id: 'matching', title: 'Matching', roots: ['matcher']},
  {id: 'overlay', title: 'Overlay', roots: ['overlay']},
  {id: 'safety', title: 'Safety', roots: ['nearest_surface', 'staleness']},
  {id: 'streams', title: 'Streams', roots: ['streams']},
  {id: 'server', title: 'Server', roots: ['server']},
  {id: 'other', title: 'Other (read-only)', roots: []},
]);

export const MATCHERS = Object.freeze(['elas', 'sgbm']);

// An integer slider over more values than this would move thousands per pixel: a number entry
// serves better (e.g. speckle_size 0 … 10⁸).
const SLIDER_MAX_INTEGER_STEPS = 10000;
// Read-only objects (the arm, the calibration) are summarised, not printed whole.
const READ_ONLY_SUMMARY_CHARS = 48;

const WORDS = {
  jpeg: 'JPEG', fps: 'fps', lr: 'left-right', disp: 'disparity', disp12: 'left-right',
  incon: 'inconsistency', ipol: 'interpolation', sradius: 'search radius', elas: 'ELAS',
  sgbm: 'SGBM', dn: 'DN', hz: 'Hz', max: 'max', min: 'min',
};
// Where the words of the pointer would not say it: the matcher switch.
const LABELS = {'/matcher/type': 'active matcher'};
// A trailing name segment that only repeats the unit (alpha_mm → "alpha" + "mm").
const UNIT_SUFFIXES = new Set(['mm', 'ms', 'px', 'dn', 'hz', 'deg', 's']);

/** The segments of a JSON Pointer (RFC 6901), unescaped. "" → []. */
export function pointerSegments(pointer) {
  if (pointer === '') return [];
  if (typeof pointer !== 'string' || !pointer.startsWith('/')) {
    throw new Error(`not a JSON Pointer: ${JSON.stringify(pointer)} (expected "" or "/a/b")`);
  }
  return pointer.slice(1).split('/').map((s) => s.replaceAll('~1', '/').replaceAll('~0', '~'));
}

export function pointerFromSegments(segments) {
  return segments.map((s) => '/' + String(s).replaceAll('~', '~0').replaceAll('/', '~1')).join('');
}

/** The value at `pointer` in `document`, or undefined when it is not there. */
export function valueAt(document, pointer) {
  let node = document;
  for (const segment of pointerSegments(pointer)) {
    if (node === null || typeof node !== 'object' || !Object.hasOwn(node, segment)) {
      return undefined;
    }
    node = node[segment];
  }
  return node;
}

/** The group id of a pointer ("other" when no group holds it). */
export function groupOf(pointer) {
  const root = pointerSegments(pointer)[0];
  const group = GROUPS.find((g) => g.roots.includes(root));
  return group ? group.id : 'other';
}

/** 'elas' | 'sgbm' for a matcher's own settings, else null. */
export function matcherOf(pointer) {
  const [root, section] = pointerSegments(pointer);
  return root === 'matcher' && MATCHERS.includes(section) ? section : null;
}

function humanise(segment, unit) {
  const words = segment.split('_');
  if (unit && words.length > 1 && UNIT_SUFFIXES.has(words[words.length - 1].toLowerCase())) {
    words.pop();
  }
  return words.map((w) => WORDS[w.toLowerCase()] ?? w).join(' ');
}

/**
 * What a person reads beside the control: the pointer's segments in words, without the
 * group's own root (shown as the group's title) where the group has only one, and without the
 * matcher's name (the matcher switch says which one is shown).
 */
export function labelOf(pointer, unit = '') {
  if (Object.hasOwn(LABELS, pointer)) return LABELS[pointer];
  const segments = pointerSegments(pointer);
  const group = GROUPS.find((g) => g.roots.includes(segments[0]));
  let shown = segments;
  if (group && group.roots.length === 1 && segments.length > 1) shown = segments.slice(1);
  if (matcherOf(pointer)) shown = segments.slice(2);
  const last = shown.length - 1;
  return shown.map((s, i) => humanise(s, i === last ? unit : '')).join(' · ');
}

function schemaType(node) {
  if (Array.isArray(node.enum)) return 'enum';
  const type = Array.isArray(node.type) ? node.type.find((t) => t !== 'null') : node.type;
  return typeof type === 'string' ? type : null;
}

function finite(x) {
  return typeof x === 'number' && Number.isFinite(x);
}

/** A round step giving about a thousand positions over [min, max]; 1 for integers. */
export function stepFor(type, min, max) {
  if (type === 'integer') return 1;
  if (!finite(min) || !finite(max) || max <= min) return 'any';
  const exponent = Math.floor(Math.log10(max - min)) - 3;
  return Number((10 ** exponent).toPrecision(1));
}

function decimalsOf(step) {
  if (typeof step !== 'number') return 6;
  const text = String(step);
  if (text.includes('e-')) return Number(text.split('e-')[1]);
  return text.includes('.') ? text.split('.')[1].length : 0;
}

/** A slider position rounded to the widget's step (no 0.55000000001 sent to the server). */
export function roundToStep(widget, value) {
  if (widget.type === 'integer') return Math.round(value);
  const decimals = decimalsOf(widget.step);
  return Number(value.toFixed(Math.min(decimals, 12)));
}

function bounds(node) {
  const min = finite(node.minimum) ? {value: node.minimum, exclusive: false}
      : finite(node.exclusiveMinimum) ? {value: node.exclusiveMinimum, exclusive: true}
      : null;
  const max = finite(node.maximum) ? {value: node.maximum, exclusive: false}
      : finite(node.exclusiveMaximum) ? {value: node.exclusiveMaximum, exclusive: true}
      : null;
  return {min, max};
}

/** The range in the server's words: "0 … 1", "more than 0, at most 120", "" when unbounded. */
export function rangeText(widget) {
  const {min, max} = widget;
  if (min && max && !min.exclusive && !max.exclusive) return `${min.value} … ${max.value}`;
  const parts = [];
  if (min) parts.push(`${min.exclusive ? 'more than' : 'at least'} ${min.value}`);
  if (max) parts.push(`${max.exclusive ? 'less than' : 'at most'} ${max.value}`);
  return parts.join(', ');
}

function kindOf(type, node, min, max) {
  if (type === 'boolean') return Kind.TOGGLE;
  if (type === 'enum') return Kind.SELECT;
  if (type === 'number' || type === 'integer') {
    if (!min || !max) return Kind.NUMBER;
    if (type === 'integer' && max.value - min.value > SLIDER_MAX_INTEGER_STEPS) return Kind.NUMBER;
    return Kind.SLIDER;
  }
  if (type === 'string') return Kind.TEXT;
  return null;
}

function makeWidget(pointer, node, readOnly) {
  const unit = typeof node['x-unit'] === 'string' ? node['x-unit'] : '';
  const type = schemaType(node);
  const {min, max} = bounds(node);
  const widget = {
    pointer,
    label: labelOf(pointer, unit),
    description: typeof node.description === 'string' ? node.description : '',
    unit,
    type,
    kind: readOnly ? Kind.READ_ONLY : kindOf(type, node, min, max),
    min,
    max,
    step: type === 'number' || type === 'integer' ? stepFor(type, min?.value, max?.value) : null,
    options: type === 'enum' ? node.enum.map(String) : [],
    effect: readOnly ? null : node['x-effect'],
    group: groupOf(pointer),
    matcher: matcherOf(pointer),
    readOnly,
  };
  if (widget.kind === Kind.SLIDER) {
    // The slider's own ends: an excluded bound is not a position it may take.
    const step = widget.step;
    widget.sliderMin = min.exclusive ? roundToStep(widget, min.value + step) : min.value;
    widget.sliderMax = max.exclusive ? roundToStep(widget, max.value - step) : max.value;
  }
  return widget;
}

/**
 * The widgets of GET api/v1/params/schema in document order.
 * @returns {{ok: true, widgets: object[]} | {ok: false, error: string}}
 */
export function widgetsFromSchema(schema) {
  if (schema === null || typeof schema !== 'object' || Array.isArray(schema) ||
      schema.properties === null || typeof schema.properties !== 'object') {
    return {
      ok: false,
      error: 'the parameter schema is not a JSON Schema object with "properties" ' +
          '(expected the body of GET api/v1/params/schema)',
    };
  }
  const widgets = [];
  const problems = [];
  const walk = (node, segments) => {
    for (const [key, child] of Object.entries(node.properties)) {
      if (child === null || typeof child !== 'object') continue;
      const childSegments = [...segments, key];
      const pointer = pointerFromSegments(childSegments);
      if (typeof child['x-effect'] === 'string') {
        if (!Object.values(Effect).includes(child['x-effect'])) {
          problems.push(`${pointer}: x-effect "${child['x-effect']}" is none of live, rebuild, restart`);
          continue;
        }
        const widget = makeWidget(pointer, child, false);
        if (widget.kind === null) {
          problems.push(`${pointer}: type ${JSON.stringify(child.type)} has no widget`);
          continue;
        }
        widgets.push(widget);
      } else if (child.readOnly === true) {
        widgets.push(makeWidget(pointer, child, true));
      } else if (child.properties && typeof child.properties === 'object') {
        walk(child, childSegments);
      }
    }
  };
  walk(schema, []);
  if (widgets.every((w) => w.readOnly)) {
    return {
      ok: false,
      error: 'the parameter schema names no changeable parameter (no "x-effect" anywhere)' +
          (problems.length ? `: ${problems.join('; ')}` : ''),
    };
  }
  return {ok: true, widgets, problems};
}

/** The widgets of one group; the matching group keeps only the active matcher's settings. */
export function widgetsOfGroup(widgets, groupId, activeMatcher) {
  return widgets.filter(
      (w) => w.group === groupId && (w.matcher === null || w.matcher === activeMatcher));
}

/** The document's matcher type ('elas' | 'sgbm'), or null. */
export function activeMatcher(params) {
  const type = valueAt(params ?? {}, '/matcher/type');
  return MATCHERS.includes(type) ? type : null;
}

/**
 * The params document from what the 'params' event carries: the GET api/v1/params body, or an
 * object wrapping it in `params` (a PATCH answer or the telemetry "params" message).
 */
export function effectiveDocument(payload) {
  if (payload === null || typeof payload !== 'object' || Array.isArray(payload)) return null;
  if (payload.params && typeof payload.params === 'object' && !('overlay' in payload)) {
    return payload.params;
  }
  return payload;
}

/** The effective value as the control shows it (text), "—" when the document lacks it. */
export function displayValue(widget, value) {
  if (value === undefined || value === null) return '—';
  if (widget.kind === Kind.READ_ONLY) {
    const text = Array.isArray(value) ? `${value.length} values`
        : typeof value === 'object' ? `{${Object.keys(value).join(', ')}}` : String(value);
    return text.length > READ_ONLY_SUMMARY_CHARS
        ? `${text.slice(0, READ_ONLY_SUMMARY_CHARS - 1)}…` : text;
  }
  if (typeof value === 'boolean') return value ? 'on' : 'off';
  return String(value);
}

/** "applies after rebuild" / "applies after restart" / "" (live). */
export function effectNote(widget) {
  if (widget.effect === Effect.REBUILD) return 'applies after rebuild';
  if (widget.effect === Effect.RESTART) return 'applies after restart';
  return '';
}

/**
 * An entry made in a control, checked for its type only: the range is the server's to judge,
 * and its refusal is what the widget shows.
 * @param raw  the control's value: a string (entry, select), a boolean (toggle)
 * @returns {{ok: true, value} | {ok: false, message: string}}
 */
export function parseEntry(widget, raw) {
  if (widget.readOnly) return {ok: false, message: `${widget.pointer} is read-only`};
  switch (widget.type) {
    case 'boolean':
      if (typeof raw === 'boolean') return {ok: true, value: raw};
      return {ok: false, message: `expected on or off, not ${JSON.stringify(raw)}`};
    case 'enum':
      if (widget.options.includes(raw)) return {ok: true, value: raw};
      return {ok: false, message: `expected one of ${widget.options.join(', ')}, not ${JSON.stringify(raw)}`};
    case 'number':
    case 'integer': {
      const text = String(raw).trim().replace(/\u2212/g, '-');
      const value = text === '' ? NaN : Number(text);
      if (!Number.isFinite(value)) {
        return {ok: false, message: `expected a number${widget.unit ? ` in ${widget.unit}` : ''}, not "${text}"`};
      }
      if (widget.type === 'integer' && !Number.isInteger(value)) {
        return {ok: false, message: `expected a whole number, not ${text}`};
      }
      return {ok: true, value};
    }
    case 'string': {
      const text = String(raw).trim();
      if (text === '') return {ok: false, message: 'expected some text, not nothing'};
      return {ok: true, value: text};
    }
    default:
      return {ok: false, message: `${widget.pointer} has no editable type`};
  }
}

/** The RFC 7396 merge patch setting `pointer` to `value`: "/overlay/alpha", 0.3 → {overlay: {alpha: 0.3}}. */
export function mergePatchFor(pointer, value) {
  const segments = pointerSegments(pointer);
  if (segments.length === 0) throw new Error('a merge patch needs a pointer below the document');
  let patch = value;
  for (let i = segments.length - 1; i >= 0; --i) patch = {[segments[i]]: patch};
  return patch;
}

function within(inner, outer) {
  return inner === outer || outer === '' || inner.startsWith(outer + '/');
}

/**
 * What a refusal says about each widget. `answer` is ctx.api.request's result (or its
 * `problem`: the body's "error"). A problem whose path is a widget's pointer goes to that
 * widget; a path above the widget pointers named in `sent` (a whole object refused) goes to
 * those; anything else is general, as is an answer without problems (403, 500, no answer).
 * @returns {{byPointer: Map<string, string>, general: string[]}}
 */
export function refusalMessages(answer, sent = []) {
  const byPointer = new Map();
  const general = [];
  const error = answer && typeof answer === 'object' && 'ok' in answer ? answer.problem : answer;
  const status = answer && typeof answer === 'object' && 'status' in answer ? answer.status : null;
  const add = (pointer, text) => {
    byPointer.set(pointer, byPointer.has(pointer) ? `${byPointer.get(pointer)}; ${text}` : text);
  };
  const problems = Array.isArray(error?.problems) ? error.problems : [];
  for (const problem of problems) {
    if (!problem || typeof problem !== 'object') continue;
    const path = typeof problem.path === 'string' ? problem.path : '';
    const got = 'value' in problem && problem.value !== null && typeof problem.value !== 'object'
        ? ` (got ${JSON.stringify(problem.value)})` : '';
    const text = `Refused: expected ${problem.expected ?? 'a valid value'}${got}`;
    if (sent.includes(path)) {
      add(path, text);
      continue;
    }
    const below = sent.filter((pointer) => within(pointer, path));
    if (path !== '' && below.length > 0) {
      for (const pointer of below) add(pointer, text);
    } else {
      general.push(`${path || 'the change'}: ${text}`);
    }
  }
  if (problems.length === 0) {
    const message = typeof error?.message === 'string' ? error.message
        : typeof answer?.error === 'string' ? answer.error : 'no reason given';
    const text = `Refused: ${message}${status ? ` (${status})` : ''}`;
    if (sent.length === 1) add(sent[0], text);
    general.push(text);
  }
  return {byPointer, general};
}

/**
 * "Save current as": a merge patch holding every live and rebuild parameter's effective
 * value. Restart parameters (the socket, the image size) are left out: applying a preset must
 * not move the server to another port. Both matchers' settings are kept.
 */
export function presetPatchFromParams(params, widgets) {
  let patch = {};
  for (const widget of widgets) {
    if (widget.readOnly || widget.effect === Effect.RESTART) continue;
    const value = valueAt(params, widget.pointer);
    if (value === undefined) continue;
    patch = mergeInto(patch, mergePatchFor(widget.pointer, value));
  }
  return patch;
}

function mergeInto(target, patch) {
  const out = {...target};
  for (const [key, value] of Object.entries(patch)) {
    out[key] = value && typeof value === 'object' && !Array.isArray(value) &&
            out[key] && typeof out[key] === 'object'
        ? mergeInto(out[key], value) : value;
  }
  return out;
}

const PRESET_NAME = /^[A-Za-z0-9._-]{1,64}$/;

/** null when `name` is a preset name the server takes, else what is wrong with it. */
export function presetNameProblem(name) {
  if (typeof name !== 'string' || name.trim() === '') return 'type a name for the preset';
  if (!PRESET_NAME.test(name.trim())) {
    return `"${name.trim().slice(0, 80)}" is not a preset name: expected 1-64 characters of A-Z a-z 0-9 . _ -`;
  }
  return null;
}

/** The preset list of GET api/v1/presets: [{name, pointers}] sorted by name; [] when malformed. */
export function presetList(body) {
  if (!body || !Array.isArray(body.presets)) return [];
  return body.presets
      .filter((p) => p && typeof p.name === 'string')
      .map((p) => ({name: p.name, pointers: leafPointers(p.patch ?? {})}))
      .sort((a, b) => a.name.localeCompare(b.name));
}

const PRESET_SUMMARY_POINTERS = 4;

/** What a preset sets, in a line: the pointers when few, else how many and where. */
export function presetSummary(pointers) {
  if (pointers.length <= PRESET_SUMMARY_POINTERS) return `sets ${pointers.join(', ')}`;
  const roots = [...new Set(pointers.map((p) => pointerSegments(p)[0]))];
  return `sets ${pointers.length} parameters of ${roots.join(', ')}`;
}

/** The pointers a merge patch sets. */
export function leafPointers(patch, prefix = []) {
  if (patch === null || typeof patch !== 'object' || Array.isArray(patch)) {
    return [pointerFromSegments(prefix)];
  }
  return Object.entries(patch).flatMap(([key, value]) => leafPointers(value, [...prefix, key]));
}

/**
 * At most one PATCH of a parameter in flight: while one is, newer values replace each other
 * and only the last is sent when it returns (dragging a live slider sends its newest position,
 * never a backlog).
 */
export class LatestValueSender {
  constructor() {
    this.inFlight = false;
    this.pending = undefined;
    this.hasPending = false;
  }
  /** Offers a value; true when it should be sent now (nothing in flight). */
  offer(value) {
    if (this.inFlight) {
      this.pending = value;
      this.hasPending = true;
      return false;
    }
    this.inFlight = true;
    return true;
  }
  /** The request returned: {send: true, value} when a newer value waits, else {send: false}. */
  done() {
    if (this.hasPending) {
      const value = this.pending;
      this.pending = undefined;
      this.hasPending = false;
      return {send: true, value};
    }
    this.inFlight = false;
    return {send: false};
  }
  get busy() {
    return this.inFlight;
  }
}
