// The shaft library: one page of shafts at a time from the server (search, filters, sort,
// pagination are all server-side, so 1,000 shafts never load at once), and a selection that
// survives paging for Compare.

import { shafts as shaftsApi } from "../api.js";
import { debounce, emptyState, errorPanel, formatDate, h, hashQuery, replaceChildren, setHashQuery } from "../dom.js";
import { fmt, fromApi, unit } from "../units.js";

const PAGE_SIZES = [25, 50, 100];
const SELECTION_KEY = "shaftlab.selection";

// Columns: key is the API's sort key (ShaftOut field name); quantity, when set, converts units.
const COLUMNS = [
  { key: "name", label: "Name" },
  { key: "manufacturer", label: "Manufacturer" },
  { key: "model", label: "Model", sortable: false },
  { key: "flex", label: "Flex" },
  { key: "length_in", label: "Length", quantity: "length", api: "in", num: true },
  { key: "mass_g", label: "Mass", quantity: "mass", api: "g", num: true },
  { key: "measurement_count", label: "Measurements", num: true, sortable: false },
  { key: "created_at", label: "Added" },
];

export function loadSelection() {
  try {
    const raw = JSON.parse(sessionStorage.getItem(SELECTION_KEY) ?? "[]");
    return new Map(raw.map((item) => [String(item.id), item.name]));
  } catch {
    return new Map();
  }
}

export function saveSelection(selection) {
  sessionStorage.setItem(SELECTION_KEY, JSON.stringify([...selection].map(([id, name]) => ({ id, name }))));
}

function readQuery() {
  const q = hashQuery();
  return {
    q: q.q ?? "",
    manufacturer: q.manufacturer ?? "",
    flex: q.flex ?? "",
    tag: q.tag ?? "",
    sort: q.sort ?? "name",
    page: Math.max(1, Number.parseInt(q.page ?? "1", 10) || 1),
    page_size: PAGE_SIZES.includes(Number(q.page_size)) ? Number(q.page_size) : 50,
  };
}

function cellText(col, shaft) {
  const value = shaft[col.key];
  if (col.key === "created_at") return formatDate(value);
  if (col.quantity) return value === null || value === undefined ? "—" : fmt(col.quantity, fromApi[col.api](value), { withUnit: false });
  return value ?? "—";
}

export function render(container) {
  const query = readQuery();
  const selection = loadSelection();
  const status = h("p", { class: "muted", role: "status", id: "library-status" }, "Loading shafts…");
  const tableHolder = h("div", { id: "library-table" });
  const compareButton = h("button", { type: "button", class: "primary", id: "compare-selected" });
  const clearButton = h("button", { type: "button", id: "clear-selection" }, "Clear selection");

  function go(changes, replace = false) {
    const next = { ...query, ...changes };
    if (next.page_size === 50) delete next.page_size;
    if (next.page === 1) delete next.page;
    setHashQuery("/library", next, { replace: false || replace });
  }

  function updateSelectionBar() {
    compareButton.textContent = `Compare selected (${selection.size})`;
    compareButton.disabled = selection.size < 2;
    clearButton.disabled = selection.size === 0;
  }
  compareButton.addEventListener("click", () => {
    setHashQuery("/compare", { ids: [...selection.keys()].join(",") });
  });
  clearButton.addEventListener("click", () => {
    selection.clear();
    saveSelection(selection);
    updateSelectionBar();
    for (const box of tableHolder.querySelectorAll("input[type=checkbox]")) {
      box.checked = false;
      box.closest("tr")?.classList.remove("selected");
    }
  });

  const search = h("input", {
    type: "search", id: "library-search", value: query.q, placeholder: "Name, model, notes…", "aria-label": "Search shafts",
  });
  search.addEventListener("input", debounce(() => go({ q: search.value.trim(), page: 1 }), 300));
  const manufacturer = h("input", { id: "filter-manufacturer", value: query.manufacturer, placeholder: "Any" });
  manufacturer.addEventListener("change", () => go({ manufacturer: manufacturer.value.trim(), page: 1 }));
  // Flex is the maker's own label, so it is free text with the usual letters suggested.
  const flex = h("input", { id: "filter-flex", value: query.flex, placeholder: "Any", list: "flex-labels", size: 6 });
  const flexLabels = h("datalist", { id: "flex-labels" }, ["L", "A", "R", "S", "X", "TX"].map((f) => h("option", { value: f })));
  flex.addEventListener("change", () => go({ flex: flex.value, page: 1 }));
  const tag = h("input", { id: "filter-tag", value: query.tag, placeholder: "Any" });
  tag.addEventListener("change", () => go({ tag: tag.value.trim(), page: 1 }));

  replaceChildren(
    container,
    h("div", { class: "toolbar" },
      h("h1", { class: "grow" }, "Shaft library"),
      h("a", { class: "button", href: "#/upload" }, "Upload a shaft"),
      compareButton, clearButton),
    h("div", { class: "toolbar panel" },
      h("label", { class: "field grow" }, "Search", search),
      h("label", { class: "field" }, "Manufacturer", manufacturer),
      h("label", { class: "field" }, "Flex", flex, flexLabels),
      h("label", { class: "field" }, "Tag", tag)),
    status,
    tableHolder,
  );
  updateSelectionBar();

  function header(col) {
    if (col.sortable === false) return h("th", { class: col.num ? "num" : "", scope: "col" }, col.label);
    const active = query.sort === col.key || query.sort === `-${col.key}`;
    const descending = query.sort === `-${col.key}`;
    const label = col.quantity ? `${col.label} (${unit(col.quantity)})` : col.label;
    const button = h("button", { type: "button", class: "sort-button", dataset: { sort: col.key } },
      label, h("span", { class: "arrow", "aria-hidden": "true" }, active ? (descending ? "▼" : "▲") : "↕"));
    button.addEventListener("click", () => go({ sort: active && !descending ? `-${col.key}` : col.key, page: 1 }));
    return h("th", {
      class: col.num ? "num" : "", scope: "col",
      "aria-sort": active ? (descending ? "descending" : "ascending") : "none",
    }, button);
  }

  function row(shaft) {
    const id = String(shaft.id);
    const box = h("input", { type: "checkbox", checked: selection.has(id), "aria-label": `Select ${shaft.name} to compare` });
    const tr = h("tr", { class: selection.has(id) ? "selected" : "", dataset: { shaftId: id } },
      h("td", {}, box),
      COLUMNS.map((col) => h("td", { class: col.num ? "num" : "" },
        col.key === "name" ? h("a", { href: `#/shafts/${encodeURIComponent(id)}` }, shaft.name) : cellText(col, shaft))));
    box.addEventListener("change", () => {
      if (box.checked) selection.set(id, shaft.name);
      else selection.delete(id);
      tr.classList.toggle("selected", box.checked);
      saveSelection(selection);
      updateSelectionBar();
    });
    return tr;
  }

  function pager(total) {
    const pages = Math.max(1, Math.ceil(total / query.page_size));
    const prev = h("button", { type: "button", id: "page-prev", disabled: query.page <= 1 }, "‹ Previous");
    const next = h("button", { type: "button", id: "page-next", disabled: query.page >= pages }, "Next ›");
    prev.addEventListener("click", () => go({ page: query.page - 1 }));
    next.addEventListener("click", () => go({ page: query.page + 1 }));
    const size = h("select", { id: "page-size", "aria-label": "Shafts per page" },
      PAGE_SIZES.map((n) => h("option", { value: n, selected: n === query.page_size }, `${n} per page`)));
    size.addEventListener("change", () => go({ page_size: Number(size.value), page: 1 }));
    return h("div", { class: "pager" }, prev,
      h("span", { id: "page-info" }, `Page ${query.page} of ${pages}`), next, size);
  }

  const abort = new AbortController();
  const apiQuery = { ...query };
  shaftsApi.list(apiQuery, { signal: abort.signal }).then((page) => {
    const items = page.items ?? [];
    const total = page.total ?? items.length;
    const filtered = query.q || query.manufacturer || query.flex || query.tag;
    if (!items.length) {
      status.textContent = "";
      replaceChildren(tableHolder, filtered
        ? emptyState("No shafts match", "Nothing in the library matches these filters. Clear the search to see all shafts.")
        : emptyState("The library is empty", "Upload a CSV from the EI machine to add the first shaft.",
          h("a", { class: "button primary", href: "#/upload" }, "Upload a shaft")));
      return;
    }
    const first = (query.page - 1) * query.page_size + 1;
    status.textContent = `Showing ${first}–${first + items.length - 1} of ${total} shafts`;
    replaceChildren(tableHolder,
      h("div", { class: "table-wrap" },
        h("table", { class: "data", id: "shaft-table" },
          h("thead", {}, h("tr", {}, h("th", { scope: "col" }, h("span", { class: "muted" }, "Pick")), COLUMNS.map(header))),
          h("tbody", {}, items.map(row)))),
      pager(total));
    // Read by bench/bench_ui_first_paint.py: ms from navigation start to a filled table.
    performance.mark("library-rendered");
  }).catch((err) => {
    if (err.name === "AbortError") return;
    status.textContent = "";
    replaceChildren(tableHolder, errorPanel(err));
  });
  return () => abort.abort();
}
