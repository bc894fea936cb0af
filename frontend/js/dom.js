// Small DOM helpers: build elements without innerHTML, so no value from the API is ever
// interpreted as markup.

export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs ?? {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key === "class") el.className = value;
    else if (key === "dataset") Object.assign(el.dataset, value);
    else if (key.startsWith("on") && typeof value === "function") el.addEventListener(key.slice(2), value);
    else if (value === true) el.setAttribute(key, "");
    else el.setAttribute(key, String(value));
  }
  append(el, children);
  return el;
}

function append(el, children) {
  for (const child of children.flat(Infinity)) {
    if (child === undefined || child === null || child === false) continue;
    el.appendChild(child instanceof Node ? child : document.createTextNode(String(child)));
  }
}

export function replaceChildren(el, ...children) {
  el.replaceChildren();
  append(el, children);
  return el;
}

/** A plain-words error panel; lists the field errors when the server named them. */
export function errorPanel(error, { id } = {}) {
  const items = (error?.fieldErrors ?? []).filter((fe) => fe.row || fe.field || fe.column);
  return h(
    "div",
    { class: "error-panel", role: "alert", id },
    h("strong", {}, error?.message ?? String(error)),
    items.length ? h("ul", {}, items.map((fe) => h("li", {}, fe.toString()))) : null,
  );
}

export function emptyState(title, text, action) {
  return h("div", { class: "empty-state" }, h("h2", {}, title), h("p", {}, text), action ?? null);
}

export function loading(text = "Loading…") {
  return h("p", { class: "loading", role: "status" }, text);
}

export function debounce(fn, ms) {
  let timer = null;
  return (...args) => {
    clearTimeout(timer);
    timer = setTimeout(() => fn(...args), ms);
  };
}

/** Parse the query part of the current hash route ("#/library?page=2" -> {page: "2"}). */
export function hashQuery() {
  const hash = window.location.hash;
  const at = hash.indexOf("?");
  return Object.fromEntries(new URLSearchParams(at >= 0 ? hash.slice(at + 1) : ""));
}

export function setHashQuery(path, query, { replace = false } = {}) {
  const params = new URLSearchParams();
  for (const [k, v] of Object.entries(query)) if (v !== undefined && v !== null && v !== "") params.set(k, v);
  const text = params.toString();
  const target = `#${path}${text ? `?${text}` : ""}`;
  if (replace) history.replaceState(null, "", target);
  else window.location.hash = target;
}

export function formatDate(iso) {
  if (!iso) return "—";
  const d = new Date(iso);
  return Number.isNaN(d.getTime()) ? iso : d.toLocaleString();
}
