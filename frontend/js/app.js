// The app shell: hash routing between views, the signed-in user, and the unit toggle.

import { auth } from "./api.js";
import { h, replaceChildren } from "./dom.js";
import { forgetKept } from "./kept.js";
import { currentSystem, setSystem } from "./units.js";

// Views load on first use, so the first paint only needs the view being opened.
const ROUTES = [
  { pattern: /^\/login$/, view: "login", title: "Sign in", public: true },
  { pattern: /^\/library$/, view: "library", title: "Library", nav: "library" },
  { pattern: /^\/upload$/, view: "upload", title: "Upload", nav: "upload" },
  { pattern: /^\/shafts\/([^/]+)$/, view: "shaft", title: "Shaft", nav: "library" },
  { pattern: /^\/compare$/, view: "compare", title: "Compare", nav: "compare" },
  { pattern: /^\/sheet$/, view: "sheet", title: "Fitting sheet", nav: "compare" },
  { pattern: /^\/swing$/, view: "swing", title: "Swing", nav: "swing" },
  { pattern: /^\/jobs$/, view: "jobs", title: "Jobs", nav: "jobs" },
  { pattern: /^\/jobs\/([^/]+)$/, view: "job", title: "Job", nav: "jobs" },
  { pattern: /^\/studies\/([^/]+)$/, view: "study", title: "Optimisation study", nav: "jobs" },
  { pattern: /^\/fitting(?:\/([^/]+))?$/, view: "fitting", title: "Fitting tools", nav: "fitting" },
  { pattern: /^\/players(?:\/([^/]+)(?:\/(report))?)?$/, view: "players", title: "Players", nav: "players" },
];

const state = { user: null, cleanup: null, renderId: 0 };

export function currentUser() {
  return state.user;
}

function routePath() {
  const hash = window.location.hash.replace(/^#/, "");
  const path = hash.split("?")[0];
  return path || "/library";
}

function matchRoute(path) {
  for (const route of ROUTES) {
    const m = route.pattern.exec(path);
    if (m) return { route, params: m.slice(1).map(decodeURIComponent) };
  }
  return null;
}

function markNav(navKey) {
  for (const link of document.querySelectorAll("#nav a[data-nav]")) {
    if (link.dataset.nav === navKey) link.setAttribute("aria-current", "page");
    else link.removeAttribute("aria-current");
  }
}

function renderUserBox() {
  const box = document.getElementById("user-box");
  if (!state.user) {
    replaceChildren(box);
    return;
  }
  const label = state.user.user?.username ?? state.user.api_key?.name ?? "signed in";
  replaceChildren(
    box,
    h("span", { class: "user-name", id: "user-name" }, label, h("span", { class: "muted" }, ` · ${state.user.lab?.name ?? ""}`)),
    h("button", { type: "button", class: "link-button", id: "logout", onclick: logout }, "Sign out"),
  );
}

async function logout() {
  try {
    await auth.logout();
  } finally {
    state.user = null;
    renderUserBox();
    window.location.hash = "#/login";
  }
}

async function loadUser() {
  try {
    state.user = await auth.me();
  } catch {
    state.user = null;
  }
  renderUserBox();
}

export async function signedIn(user) {
  state.user = user ?? (await auth.me());
  renderUserBox();
}

async function render() {
  const renderId = ++state.renderId;
  const path = routePath();
  const main = document.getElementById("view");
  if (state.cleanup) {
    try {
      state.cleanup();
    } catch (err) {
      console.error(err);
    }
    state.cleanup = null;
  }
  const found = matchRoute(path);
  if (!found) {
    replaceChildren(main, h("div", { class: "empty-state" }, h("h2", {}, "Page not found"),
      h("p", {}, "There is no page at this address. "), h("a", { href: "#/library" }, "Go to the library")));
    return;
  }
  const { route, params } = found;
  if (!route.public && !state.user) {
    const next = encodeURIComponent(window.location.hash || "#/library");
    window.location.replace(`#/login?next=${next}`);
    return;
  }
  document.title = `${route.title} · ShaftLab`;
  markNav(route.nav);
  const module = await import(`./views/${route.view}.js`);
  if (renderId !== state.renderId) return; // the user moved on while the module loaded
  const container = h("section", { class: `view view-${route.view}`, "aria-label": route.title });
  replaceChildren(main, container);
  state.cleanup = (await module.render(container, params, { rerender: render })) ?? null;
}

function setupUnits() {
  const select = document.getElementById("unit-system");
  select.value = currentSystem();
  select.addEventListener("change", () => setSystem(select.value));
  window.addEventListener("shaftlab:units", () => render());
}

async function start() {
  setupUnits();
  window.addEventListener("shaftlab:unauthorised", () => {
    state.user = null;
    renderUserBox();
    if (!routePath().startsWith("/login")) window.location.hash = "#/login";
  });
  await loadUser();
  // Only now: a hash change while the user was still loading rendered as logged out and sent a
  // signed-in user to the login page. The render below reads whatever hash is current.
  window.addEventListener("hashchange", () => {
    forgetKept(); // kept results are for redraws of the page on screen, not for coming back to it
    render();
  });
  await render();
}

start();
