// Small DOM helpers that write only when a value changes, so a 10 Hz refresh costs no layout
// work while nothing changes.

export function byId(id) {
  const element = document.getElementById(id);
  if (element === null) throw new Error(`pilot page: element #${id} is missing from index.html`);
  return element;
}

export function setText(element, text) {
  if (element.textContent !== text) element.textContent = text;
}

export function setClass(element, name, on) {
  if (element.classList.contains(name) !== on) element.classList.toggle(name, on);
}

export function setAttr(element, name, value) {
  if (element.getAttribute(name) !== value) element.setAttribute(name, value);
}

/** Creates an element with a class and optional text. */
export function make(tag, className, text) {
  const element = document.createElement(tag);
  if (className) element.className = className;
  if (text !== undefined) element.textContent = text;
  return element;
}
