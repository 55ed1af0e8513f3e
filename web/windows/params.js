// The parameter widgets window: one control per parameter of GET api/v1/params/schema, grouped,
// showing the effective value (ctx 'params'), its unit and when a change applies; a change is a
// merge-patch PATCH, a refusal is shown beside the widget and the widget returns to the
// effective value. Presets: apply, save current as, delete. The decisions are in
// lib/widgets.js; this file only builds and updates the DOM.

import {
  activeMatcher, displayValue, Effect, effectiveDocument, effectNote, GROUPS, Kind,
  LatestValueSender, mergePatchFor, parseEntry, presetList, presetNameProblem, presetSummary,
  presetPatchFromParams, rangeText, refusalMessages, roundToStep, valueAt, widgetsFromSchema,
  widgetsOfGroup,
} from '../lib/widgets.js';

export const WINDOW = {id: 'params', title: 'Parameters'};

const SCHEMA_URL = 'api/v1/params/schema';
const PARAMS_URL = 'api/v1/params';
const PRESETS_URL = 'api/v1/presets';
const MERGE_PATCH = 'application/merge-patch+json';
// A schema that could not be read is asked for again, doubling the wait (a server whose reads
// need a role answers 401 until someone signs in; a new session asks at once).
const SCHEMA_RETRY_MS = 2000;
const SCHEMA_RETRY_MAX_MS = 30000;
// Presets change only by someone's action; another browser's is picked up within this.
const PRESETS_REFRESH_MS = 15000;
// A delete (or a replace) asks once more; the question goes away after this.
const CONFIRM_MS = 6000;
const COLLAPSED_KEY = 'rovdepth.params.collapsed';

let mountCount = 0;

function make(tag, className, text) {
  const element = document.createElement(tag);
  if (className) element.className = className;
  if (text !== undefined) element.textContent = text;
  return element;
}

function setText(element, text) {
  if (element.textContent !== text) element.textContent = text;
}

function readCollapsed() {
  try {
    const list = JSON.parse(localStorage.getItem(COLLAPSED_KEY) ?? 'null');
    return Array.isArray(list) ? new Set(list) : new Set(['other']);
  } catch {
    return new Set(['other']);
  }
}

function writeCollapsed(set) {
  try {
    localStorage.setItem(COLLAPSED_KEY, JSON.stringify([...set]));
  } catch {
    // Storage refused (private mode, quota): the groups just open as they were by default.
  }
}

export function mountWindow(root, ctx) {
  const idPrefix = `params${++mountCount}`;
  const timers = new Set();
  const unsubscribers = [];
  let disposed = false;
  let widgets = [];
  let params = effectiveDocument(ctx.params);
  let session = ctx.session;
  let restartRequired = [];
  let presets = [];
  const rows = new Map();  // pointer → row (see buildRow)
  const groupSections = new Map();

  const container = make('div', 'params');
  const readOnlyNote = make('p', 'params-note params-readonly');
  readOnlyNote.hidden = true;
  const restartNote = make('p', 'params-note params-restart');
  restartNote.hidden = true;
  const generalNote = make('p', 'params-note params-general');
  generalNote.setAttribute('role', 'status');
  const loading = make('p', 'params-note params-loading', 'Loading the parameter schema…');
  const groupsBox = make('div', 'params-groups');
  container.append(readOnlyNote, restartNote, generalNote, loading);
  const presetsBox = buildPresets();
  container.append(presetsBox.section, groupsBox);
  root.append(container);

  function later(fn, ms) {
    const timer = setTimeout(() => {
      timers.delete(timer);
      if (!disposed) fn();
    }, ms);
    timers.add(timer);
    return timer;
  }

  function canWrite() {
    return Boolean(session && session.canWrite);
  }

  function readOnlyReason() {
    if (!session) return 'Read-only until the server says who you are.';
    if (session.canWrite) return '';
    return session.readOnlyReason || 'Read-only: this session may not change parameters.';
  }

  // ---- effective values -----------------------------------------------------------------

  function onParams(payload) {
    const effective = effectiveDocument(payload);
    if (!effective) return;
    params = effective;
    refreshAll();
  }

  function refreshAll() {
    if (widgets.length === 0) return;
    const matcher = activeMatcher(params);
    for (const group of GROUPS) {
      const section = groupSections.get(group.id);
      if (!section) continue;
      const shown = new Set(widgetsOfGroup(widgets, group.id, matcher).map((w) => w.pointer));
      for (const row of section.rows) row.element.hidden = !shown.has(row.widget.pointer);
    }
    for (const row of rows.values()) refreshRow(row);
    const matchNote = groupSections.get('matching')?.note;
    if (matchNote) {
      setText(matchNote, matcher ? `Showing the ${matcher.toUpperCase()} settings (the active matcher).`
                                 : 'The active matcher is unknown: showing no matcher settings.');
    }
  }

  function refreshRow(row) {
    const {widget} = row;
    const value = params ? valueAt(params, widget.pointer) : undefined;
    row.effective = value;
    if (widget.readOnly) {
      showValue(row, value);
      return;
    }
    setText(row.current, `server: ${displayValue(widget, value)}${widget.unit && value !== undefined ? ` ${widget.unit}` : ''}`);
    row.current.hidden = !(row.busy || row.editing);
    const pending = restartRequired.includes(widget.pointer);
    row.element.classList.toggle('is-restart-pending', pending);
    if (row.effectText) {
      setText(row.effectText, pending ? 'changed: applies after restart' : effectNote(widget));
    }
    // A control being edited or sent keeps what the person did; the rest follow the server.
    if (row.busy || row.editing) return;
    showValue(row, value);
  }

  function showValue(row, value) {
    const {widget} = row;
    if (widget.kind === Kind.READ_ONLY) {
      setText(row.output, displayValue(widget, value));
      const full = value === undefined ? '' : JSON.stringify(value);
      if (row.output.title !== full) row.output.title = full;
      return;
    }
    if (widget.kind === Kind.TOGGLE) {
      row.input.checked = value === true;
      row.input.indeterminate = typeof value !== 'boolean';
      return;
    }
    const text = value === undefined || value === null ? '' : String(value);
    if (row.input.value !== text) row.input.value = text;
    if (row.slider && typeof value === 'number' && Number(row.slider.value) !== value) {
      row.slider.value = String(value);
    }
  }

  // ---- access -----------------------------------------------------------------------------

  function onSession(next) {
    session = next;
    applyAccess();
    if (widgets.length === 0) {
      schemaRetryMs = SCHEMA_RETRY_MS;
      loadSchema();
    }
  }

  function applyAccess() {
    const writable = canWrite();
    readOnlyNote.hidden = writable;
    setText(readOnlyNote, readOnlyReason());
    for (const row of rows.values()) {
      for (const control of row.controls) control.disabled = !writable;
    }
    presetsBox.setWritable(writable);
  }

  // ---- sending ------------------------------------------------------------------------------

  function setBusy(row, busy) {
    row.busy = busy;
    row.element.classList.toggle('is-busy', busy);
    row.element.setAttribute('aria-busy', String(busy));
    if (busy || !awaitedFrames.has(row.widget.pointer)) setText(row.status, busy ? 'sending…' : '');
    const anyBusy = [...rows.values()].some((r) => r.busy);
    container.setAttribute('aria-busy', String(anyBusy));
  }

  function setMessage(row, text) {
    setText(row.message, text);
    row.message.hidden = text === '';
    row.element.classList.toggle('is-refused', text !== '');
  }

  function showGeneral(texts) {
    setText(generalNote, texts.join(' '));
  }

  /** A value the person chose for `row`: checked, then sent (one PATCH in flight per row). */
  function commit(row, raw) {
    const parsed = parseEntry(row.widget, raw);
    if (!parsed.ok) {
      setMessage(row, `Not sent: ${parsed.message}.`);
      row.editing = false;
      showValue(row, row.effective);
      return;
    }
    // Read-only sessions have every control disabled, so no write is attempted from this
    // window; a control forced open (devtools, a script) gets here, and then the server, not
    // the page, decides: its 403 is shown beside the widget like any refusal.
    if (parsed.value === row.effective && !row.sender.busy) {
      setMessage(row, '');
      row.editing = false;
      return;
    }
    if (row.sender.busy && parsed.value === row.lastOffered) return;
    row.lastOffered = parsed.value;
    if (row.sender.offer(parsed.value)) send(row, parsed.value);
  }

  async function send(row, value) {
    setBusy(row, true);
    const answer = await ctx.api.request(
        'PATCH', PARAMS_URL, mergePatchFor(row.widget.pointer, value), {contentType: MERGE_PATCH});
    if (disposed) return;
    if (answer.ok) {
      setMessage(row, '');
      showGeneral([]);
      acceptAnswer(answer.body);
      const fromFrame = answer.body?.applies_from_frame;
      if (Number.isInteger(fromFrame) && row.widget.effect === Effect.REBUILD) {
        awaitFrame(row, fromFrame);
      }
    } else {
      const {byPointer, general} = refusalMessages(answer, [row.widget.pointer]);
      setMessage(row, byPointer.get(row.widget.pointer) ?? general[0] ?? 'Refused.');
      const elsewhere = general.filter((text) => text !== byPointer.get(row.widget.pointer));
      showGeneral(elsewhere);
      ctx.notify?.(`${row.widget.pointer}: ${byPointer.get(row.widget.pointer) ?? general[0]}`,
                   'error');
    }
    const next = row.sender.done();
    if (next.send) {
      send(row, next.value);
      return;
    }
    row.lastOffered = undefined;
    row.editing = false;
    setBusy(row, false);
    // Refused or accepted, the control now shows what the server holds.
    refreshRow(row);
  }

  // Rows whose accepted change takes effect from a later frame (a rebuild): pointer → frame.
  // The row says so until the status shows that frame (or a later one).
  const awaitedFrames = new Map();

  function awaitFrame(row, sequence) {
    awaitedFrames.set(row.widget.pointer, sequence);
    row.element.classList.add('is-applying');
    setText(row.status, `accepted: applies from frame ${sequence}`);
    onStatus(ctx.status);
  }

  function onStatus(status) {
    const shown = status?.frame?.sequence;
    if (awaitedFrames.size === 0 || !Number.isInteger(shown)) return;
    for (const [pointer, sequence] of awaitedFrames) {
      if (shown < sequence) continue;
      awaitedFrames.delete(pointer);
      const row = rows.get(pointer);
      if (!row || row.busy) continue;
      row.element.classList.remove('is-applying');
      setText(row.status, `applied from frame ${sequence}`);
    }
  }

  /** A 200 of PATCH or of a preset's apply: {params, changed, restart_required}. */
  function acceptAnswer(body) {
    if (body && Array.isArray(body.restart_required)) {
      restartRequired = body.restart_required.filter((p) => typeof p === 'string');
      restartNote.hidden = restartRequired.length === 0;
      setText(restartNote, restartRequired.length
          ? `Saved, applies after a restart of the server: ${restartRequired.join(', ')}.` : '');
    }
    const effective = effectiveDocument(body);
    if (effective) params = effective;
    refreshAll();
    ctx.paramsChanged?.();
  }

  // ---- building ----------------------------------------------------------------------------

  function buildRow(widget, index) {
    const id = `${idPrefix}-${index}`;
    const element = make('div', 'param');
    element.dataset.pointer = widget.pointer;
    element.dataset.kind = widget.kind;
    if (widget.effect) element.dataset.effect = widget.effect;
    const head = make('div', 'param-head');
    const label = make('label', 'param-label', widget.label);
    label.htmlFor = id;
    head.append(label);
    if (widget.unit) head.append(make('span', 'param-unit', widget.unit));
    const row = {
      widget, element, controls: [], input: null, slider: null, output: null,
      effective: undefined, busy: false, editing: false, lastOffered: undefined,
      sender: new LatestValueSender(),
    };
    const body = make('div', 'param-body');
    const describedBy = [];
    if (widget.description) {
      // The schema's description: a tooltip, and read out with the control.
      element.title = widget.description;
      const description = make('span', 'sr-only', widget.description);
      description.id = `${id}-description`;
      describedBy.push(description.id);
      head.append(description);
    }
    const range = rangeText(widget);

    switch (widget.kind) {
      case Kind.READ_ONLY: {
        const output = make('output', 'param-readonly-value', '—');
        output.id = id;
        output.setAttribute('name', widget.pointer);
        row.output = output;
        body.append(output);
        break;
      }
      case Kind.TOGGLE: {
        const input = make('input', 'param-switch');
        input.type = 'checkbox';
        input.id = id;
        input.name = widget.pointer;
        input.setAttribute('role', 'switch');
        input.addEventListener('change', () => commit(row, input.checked));
        row.input = input;
        row.controls.push(input);
        body.append(input);
        break;
      }
      case Kind.SELECT: {
        const select = make('select', 'param-choice');
        select.id = id;
        select.name = widget.pointer;
        for (const option of widget.options) select.append(new Option(option, option));
        select.addEventListener('change', () => commit(row, select.value));
        row.input = select;
        row.controls.push(select);
        body.append(select);
        break;
      }
      default: {
        const input = make('input', 'param-entry');
        input.id = id;
        input.name = widget.pointer;
        // No min/max on the field: the range is the server's to judge, so that an entry out of
        // range is sent and its refusal shown. The step only sets what the arrows move by.
        input.type = widget.type === 'string' ? 'text' : 'number';
        if (input.type === 'number') input.step = String(widget.step ?? 'any');
        input.autocomplete = 'off';
        input.spellcheck = false;
        input.addEventListener('input', () => {
          row.editing = true;
          row.current.hidden = false;
        });
        input.addEventListener('change', () => commit(row, input.value));
        input.addEventListener('keydown', (event) => {
          if (event.key === 'Enter') {
            event.preventDefault();
            commit(row, input.value);
          } else if (event.key === 'Escape') {
            row.editing = false;
            showValue(row, row.effective);
          }
        });
        input.addEventListener('blur', () => {
          if (!row.busy) row.editing = false;
        });
        row.input = input;
        if (widget.kind === Kind.SLIDER) {
          const slider = make('input', 'param-slider');
          slider.type = 'range';
          slider.min = String(widget.sliderMin);
          slider.max = String(widget.sliderMax);
          slider.step = String(widget.step);
          slider.setAttribute('aria-label', `${widget.label} (slider${widget.unit ? `, ${widget.unit}` : ''})`);
          slider.dataset.pointer = widget.pointer;
          // Live parameters follow the drag (one PATCH in flight, the newest position next);
          // the others are sent once, on release, since each change rebuilds a component.
          slider.addEventListener('input', () => {
            row.editing = true;
            row.current.hidden = false;
            const value = roundToStep(widget, Number(slider.value));
            input.value = String(value);
            if (widget.effect === Effect.LIVE) commit(row, String(value));
          });
          slider.addEventListener('change', () => {
            commit(row, String(roundToStep(widget, Number(slider.value))));
          });
          row.slider = slider;
          row.controls.push(slider);
          body.append(slider);
        }
        row.controls.push(input);
        body.append(input);
      }
    }
    if (widget.readOnly) {
      element.append(head, body);
      return row;
    }
    // The server's value, shown apart while the control holds something else (an edit, a
    // value in flight); the control itself shows it otherwise.
    const current = make('span', 'param-current');
    current.id = `${id}-current`;
    current.hidden = true;
    describedBy.push(current.id);
    row.current = current;
    const meta = make('div', 'param-meta');
    meta.append(current);
    if (range) {
      const rangeElement = make('span', 'param-range', `range ${range}`);
      rangeElement.id = `${id}-range`;
      describedBy.push(rangeElement.id);
      meta.append(rangeElement);
    }
    if (effectNote(widget)) {
      row.effectText = make('span', 'param-effect', effectNote(widget));
      row.effectText.id = `${id}-effect`;
      describedBy.push(row.effectText.id);
      meta.append(row.effectText);
    }
    const status = make('span', 'param-status');
    status.setAttribute('aria-live', 'polite');
    row.status = status;
    meta.append(status);
    const message = make('p', 'param-message');
    message.id = `${id}-message`;
    message.setAttribute('role', 'alert');
    message.hidden = true;
    row.message = message;
    describedBy.push(message.id);
    for (const control of row.controls) control.setAttribute('aria-describedby', describedBy.join(' '));
    element.append(head, body, meta, message);
    return row;
  }

  function buildGroups() {
    const collapsed = readCollapsed();
    let index = 0;
    for (const group of GROUPS) {
      const members = widgets.filter((w) => w.group === group.id);
      if (members.length === 0) continue;
      const details = make('details', 'params-group');
      details.dataset.group = group.id;
      details.open = !collapsed.has(group.id);
      const summary = make('summary', 'params-group-title', group.title);
      details.append(summary);
      details.addEventListener('toggle', () => {
        const set = readCollapsed();
        if (details.open) set.delete(group.id); else set.add(group.id);
        writeCollapsed(set);
      });
      const section = {details, rows: [], note: null};
      if (group.id === 'matching') {
        section.note = make('p', 'params-group-note');
        details.append(section.note);
      }
      // Editable first, by the order of the group's roots (source, rig, rectification); what
      // only the config file sets comes after, compact.
      // The matcher switch (/matcher/type) before the matcher's own settings.
      const rootRank = (w) => group.roots.indexOf(w.pointer.split('/')[1]) * 2 + (w.matcher ? 1 : 0);
      const ordered = members.map((w, i) => ({w, i})).sort(
          (a, b) => rootRank(a.w) - rootRank(b.w) || a.i - b.i).map(({w}) => w);
      const list = make('div', 'params-list');
      const fixed = make('div', 'params-list params-fixed');
      for (const widget of ordered) {
        const row = buildRow(widget, index++);
        rows.set(widget.pointer, row);
        section.rows.push(row);
        (widget.readOnly ? fixed : list).append(row.element);
      }
      if (list.childElementCount) details.append(list);
      if (fixed.childElementCount) {
        details.append(make('p', 'params-fixed-title', 'Set in the config file (read-only here)'), fixed);
      }
      groupSections.set(group.id, section);
      groupsBox.append(details);
    }
  }

  // ---- presets -------------------------------------------------------------------------------

  function buildPresets() {
    const section = make('details', 'params-group params-presets');
    section.dataset.group = 'presets';
    section.open = true;
    section.append(make('summary', 'params-group-title', 'Presets'));
    const list = make('ul', 'preset-list');
    const form = make('form', 'preset-save');
    form.setAttribute('novalidate', '');
    const nameId = `${idPrefix}-preset-name`;
    const nameLabel = make('label', 'preset-save-label', 'Save current as');
    nameLabel.htmlFor = nameId;
    const nameInput = make('input', 'preset-name');
    nameInput.id = nameId;
    nameInput.name = 'preset-name';
    nameInput.autocomplete = 'off';
    nameInput.spellcheck = false;
    nameInput.maxLength = 64;
    nameInput.placeholder = 'name, e.g. harbour-dive';
    const saveButton = make('button', 'preset-button', 'Save');
    saveButton.type = 'submit';
    form.append(nameLabel, nameInput, saveButton);
    const message = make('p', 'preset-message');
    message.setAttribute('role', 'status');
    section.append(list, form, message);
    let writable = false;
    let confirmReplace = null;

    const say = (text, refused = false) => {
      setText(message, text);
      message.classList.toggle('is-refused', refused);
    };
    const refused = (what, answer) => {
      const {general, byPointer} = refusalMessages(answer, []);
      const text = [...general, ...[...byPointer].map(([p, m]) => `${p}: ${m}`)].join(' ');
      say(`${what}: ${text}`, true);
      ctx.notify?.(`${what}: ${text}`, 'error');
    };

    const render = () => {
      list.replaceChildren();
      if (presets.length === 0) list.append(make('li', 'preset-empty', 'No presets saved.'));
      for (const preset of presets) {
        const item = make('li', 'preset');
        item.dataset.preset = preset.name;
        const name = make('span', 'preset-name-text', preset.name);
        const sets = make('span', 'preset-sets', presetSummary(preset.pointers));
        sets.title = preset.pointers.join('\n');
        const apply = make('button', 'preset-button', 'Apply');
        apply.type = 'button';
        apply.dataset.action = 'apply';
        apply.setAttribute('aria-label', `Apply preset ${preset.name}`);
        apply.addEventListener('click', () => applyPreset(preset.name, apply));
        const remove = make('button', 'preset-button preset-delete', 'Delete');
        remove.type = 'button';
        remove.dataset.action = 'delete';
        remove.setAttribute('aria-label', `Delete preset ${preset.name}`);
        remove.addEventListener('click', () => deletePreset(preset.name, remove));
        for (const button of [apply, remove]) button.disabled = !writable;
        item.append(name, sets, apply, remove);
        list.append(item);
      }
    };

    const applyPreset = async (name, button) => {
      if (!writable) return;
      button.disabled = true;
      say(`Applying ${name}…`);
      const answer = await ctx.api.request('POST', `${PRESETS_URL}/${encodeURIComponent(name)}/apply`, null);
      if (disposed) return;
      button.disabled = !writable;
      if (!answer.ok) return refused(`Preset ${name} not applied`, answer);
      const changed = Array.isArray(answer.body?.changed) ? answer.body.changed : [];
      say(changed.length ? `Applied ${name}: changed ${changed.join(', ')}.`
                         : `Applied ${name}: nothing changed (already in effect).`);
      acceptAnswer(answer.body);
    };

    const deletePreset = async (name, button) => {
      if (!writable) return;
      // Deleting cannot be undone: the first click asks, the second deletes.
      if (button.dataset.confirm !== 'yes') {
        button.dataset.confirm = 'yes';
        button.textContent = 'Confirm delete';
        button.setAttribute('aria-label', `Confirm: delete preset ${name}`);
        later(() => {
          button.dataset.confirm = '';
          button.textContent = 'Delete';
          button.setAttribute('aria-label', `Delete preset ${name}`);
        }, CONFIRM_MS);
        return;
      }
      button.disabled = true;
      const answer = await ctx.api.request('DELETE', `${PRESETS_URL}/${encodeURIComponent(name)}`, null);
      if (disposed) return;
      if (!answer.ok) {
        button.disabled = !writable;
        return refused(`Preset ${name} not deleted`, answer);
      }
      say(`Deleted ${name}.`);
      await load();
    };

    form.addEventListener('submit', async (event) => {
      event.preventDefault();
      if (!writable) return;
      const problem = presetNameProblem(nameInput.value);
      if (problem) return say(`Not saved: ${problem}.`, true);
      if (!params || widgets.length === 0) {
        return say('Not saved: the current parameters are not known yet.', true);
      }
      const name = nameInput.value.trim();
      if (presets.some((p) => p.name === name) && confirmReplace !== name) {
        confirmReplace = name;
        saveButton.textContent = 'Replace';
        say(`A preset named ${name} exists: press Replace to overwrite it.`);
        later(() => {
          confirmReplace = null;
          saveButton.textContent = 'Save';
        }, CONFIRM_MS);
        return;
      }
      confirmReplace = null;
      saveButton.textContent = 'Save';
      saveButton.disabled = true;
      const answer = await ctx.api.request('PUT', `${PRESETS_URL}/${encodeURIComponent(name)}`,
                                           presetPatchFromParams(params, widgets));
      if (disposed) return;
      saveButton.disabled = !writable;
      if (!answer.ok) return refused(`Preset ${name} not saved`, answer);
      say(answer.status === 201 ? `Saved the current parameters as ${name}.`
                                : `Replaced ${name} with the current parameters.`);
      nameInput.value = '';
      await load();
    });

    const load = async () => {
      const answer = await ctx.api.request('GET', PRESETS_URL, null);
      if (disposed) return;
      if (!answer.ok) {
        say(`The presets could not be read: ${answer.problem?.message ?? answer.error ?? answer.status}.`, true);
        return;
      }
      presets = presetList(answer.body);
      render();
    };

    return {
      section,
      load,
      setWritable(next) {
        writable = next;
        nameInput.disabled = !next;
        saveButton.disabled = !next;
        render();
      },
    };
  }

  function refreshPresetsPeriodically() {
    presetsBox.load();
    later(refreshPresetsPeriodically, PRESETS_REFRESH_MS);
  }

  // ---- start ------------------------------------------------------------------------------------

  let schemaRetryMs = SCHEMA_RETRY_MS;
  let schemaTimer = null;
  let schemaLoading = false;

  async function loadSchema() {
    if (schemaLoading || widgets.length > 0) return;
    schemaLoading = true;
    clearTimeout(schemaTimer);
    timers.delete(schemaTimer);
    const answer = await ctx.api.request('GET', SCHEMA_URL, null);
    schemaLoading = false;
    if (disposed) return;
    const parsed = answer.ok ? widgetsFromSchema(answer.body)
        : {ok: false, error: `GET ${SCHEMA_URL} failed: ${answer.problem?.message ?? answer.error ?? `HTTP ${answer.status}`}`};
    if (!parsed.ok) {
      setText(loading, `The parameters cannot be shown: ${parsed.error}. Trying again…`);
      loading.classList.add('is-refused');
      schemaTimer = later(loadSchema, schemaRetryMs);
      schemaRetryMs = Math.min(schemaRetryMs * 2, SCHEMA_RETRY_MAX_MS);
      return;
    }
    widgets = parsed.widgets;
    loading.remove();
    buildGroups();
    applyAccess();
    if (!params) {
      // ctx fetches the document at start; if this window came first, ask once ourselves.
      const current = await ctx.api.request('GET', PARAMS_URL, null);
      if (disposed) return;
      if (current.ok && !params) params = effectiveDocument(current.body);
    }
    refreshAll();
  }

  unsubscribers.push(ctx.on('params', onParams));
  unsubscribers.push(ctx.on('session', onSession));
  unsubscribers.push(ctx.on('status', onStatus));
  // The server answers again (or other credentials): what was read before may be old.
  // 'connection' is the shell's addition to the contract's events: without it, nothing lost.
  try {
    unsubscribers.push(ctx.on('connection', () => {
      presetsBox.load();
      if (widgets.length === 0) loadSchema();
    }));
  } catch {
    // An older ctx: presets are read again every PRESETS_REFRESH_MS anyway.
  }
  applyAccess();
  loadSchema();
  refreshPresetsPeriodically();

  return {
    dispose() {
      disposed = true;
      for (const timer of timers) clearTimeout(timer);
      timers.clear();
      for (const unsubscribe of unsubscribers) unsubscribe?.();
      container.remove();
    },
    resized() {},
  };
}
