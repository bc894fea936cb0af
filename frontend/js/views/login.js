// Sign in with a lab user's name and password; the server sets the session and CSRF cookies.

import { auth } from "../api.js";
import { signedIn } from "../app.js";
import { errorPanel, h, hashQuery, replaceChildren } from "../dom.js";

function safeNext(next) {
  // Only ever go back to one of our own views, never to an address typed into the link.
  return next && next.startsWith("#/") && !next.startsWith("#/login") ? next : "#/library";
}

export function render(container) {
  const next = safeNext(hashQuery().next);
  const message = h("div", { "aria-live": "polite" });
  const username = h("input", { id: "login-username", name: "username", autocomplete: "username", required: true });
  const password = h("input", {
    id: "login-password", name: "password", type: "password", autocomplete: "current-password", required: true,
  });
  const submit = h("button", { type: "submit", class: "primary", id: "login-submit" }, "Sign in");
  const form = h(
    "form",
    { class: "panel login-card", id: "login-form", novalidate: true },
    h("h1", {}, "Sign in to ShaftLab"),
    h("label", { class: "field" }, "User name", username),
    h("label", { class: "field" }, "Password", password),
    message,
    h("div", { class: "actions" }, submit),
  );
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    if (!username.value.trim() || !password.value) {
      replaceChildren(message, errorPanel({ message: "Enter your user name and password." }));
      return;
    }
    submit.disabled = true;
    replaceChildren(message);
    try {
      await auth.login(username.value.trim(), password.value);
      await signedIn();
      window.location.hash = next;
    } catch (err) {
      const text = err.status === 401 || err.status === 400
        ? "The user name or password is not right."
        : err.message;
      replaceChildren(message, errorPanel({ ...err, message: text, fieldErrors: err.fieldErrors }));
    } finally {
      submit.disabled = false;
    }
  });
  replaceChildren(container, form);
  username.focus();
}
