// The keyboard registry: windows and the shell register single keys with a description, the
// shell dispatches them and lists them all in its help. Pure apart from the event it is given.

export class KeyRegistry {
  constructor() {
    this.entries = [];  // [{key, description, fn, owner}] in registration order
  }

  /** @returns {() => void} unregister */
  register(key, description, fn) {
    if (typeof key !== 'string' || key.length === 0)
      throw new Error(`keys.register: key must be a non-empty string such as "f", got ${key}`);
    if (typeof fn !== 'function')
      throw new Error(`keys.register("${key}"): the third argument must be a function`);
    const entry = {key, description: String(description ?? ''), fn};
    this.entries.push(entry);
    return () => {
      const i = this.entries.indexOf(entry);
      if (i >= 0) this.entries.splice(i, 1);
    };
  }

  /** What the help lists: [{key, description}], a key registered twice listed once (the latest). */
  list() {
    const byKey = new Map();
    for (const {key, description} of this.entries) byKey.set(key, {key, description});
    return [...byKey.values()];
  }

  /**
   * Runs the latest registration of the event's key; true when one ran. Keys typed into a
   * field, or with Ctrl/Alt/Meta, belong to the browser and the field.
   */
  dispatch(event) {
    if (event.ctrlKey || event.altKey || event.metaKey || event.isComposing) return false;
    if (isTypingTarget(event.target)) return false;
    for (let i = this.entries.length - 1; i >= 0; i--) {
      if (this.entries[i].key === event.key) {
        this.entries[i].fn(event);
        return true;
      }
    }
    return false;
  }
}

function isTypingTarget(target) {
  if (!target || typeof target !== 'object') return false;
  if (target.isContentEditable) return true;
  const tag = String(target.tagName ?? '').toLowerCase();
  if (tag === 'textarea' || tag === 'select') return true;
  if (tag !== 'input') return false;
  const type = String(target.type ?? 'text').toLowerCase();
  return !['checkbox', 'radio', 'button', 'submit', 'reset', 'range', 'color'].includes(type);
}
