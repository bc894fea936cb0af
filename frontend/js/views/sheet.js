// The printable fitting sheet (issue 13 item 5): #/sheet?ids=1 for one shaft, ?ids=1,2[,3] for a
// comparison.  One page of the shaft's identity, EI profile chart, zonal frequencies, buckling and
// static kickpoints, flex (from the same standard as the cpm), and a robot swing with the tour
// driver golfer (POST /simulations/swing, the API's defaults), in the page's unit system.
// frontend/css/print.css lays it out for A4 and Letter; "Print" calls the browser's print.

import { request, shafts as shaftsApi, simulations } from "../api.js";
import { PALETTE, plot } from "../charts.js";
import { errorPanel, h, hashQuery, loading, replaceChildren } from "../dom.js";
import { keptFor } from "../kept.js";
import { axisTitle, CPM_PER_HZ, fmt, fromApi, show, unit } from "../units.js";

const MAX_SHAFTS = 3;
const GOLFER = "pga-tour";

async function loadOne(id) {
  const [shaft, measurements] = await Promise.all([shaftsApi.get(id), shaftsApi.measurements(id)]);
  const list = measurements.items ?? measurements;
  const latest = list.length ? await shaftsApi.measurement(id, list[list.length - 1].id ?? list[0].id) : null;
  const analysis = await request("GET", `/shafts/${encodeURIComponent(id)}/analysis`);
  let swing = null;
  let swingError = null;
  try {
    swing = await simulations.swing({ shaft_id: Number(id), golfer: GOLFER });
  } catch (err) {
    swingError = err;
  }
  return { shaft, latest, suite: analysis.result, swing, swingError };
}

const cpmText = (cpm) => fmt("frequency", cpm / CPM_PER_HZ);
const lengthText = (mm) => fmt("position", mm / 1e3);

function identityRow(entries) {
  return [
    ["Manufacturer", (e) => e.shaft.manufacturer || "—"],
    ["Model", (e) => e.shaft.model || "—"],
    ["Flex (label)", (e) => e.shaft.flex || "—"],
    ["Length", (e) => fmt("length", fromApi.in(e.shaft.length_in))],
    ["Mass", (e) => fmt("mass", fromApi.g(e.shaft.mass_g))],
    ["Balance point", (e) => (e.shaft.balance_point_in ? fmt("length", fromApi.in(e.shaft.balance_point_in)) : "—")],
  ].map(([label, get]) => h("tr", {}, h("th", { scope: "row" }, label), entries.map((e) => h("td", { class: "num" }, get(e)))));
}

function labRows(entries) {
  const zones = [...new Set(entries.flatMap((e) => (e.suite?.zonal ?? []).map((z) => Math.round(z.cantilever_mm))))]
    .sort((a, b) => b - a);
  const zoneRows = zones.map((mm) => h("tr", {}, h("th", { scope: "row" }, `Frequency, ${lengthText(mm)} from the tip`),
    entries.map((e) => {
      const z = (e.suite?.zonal ?? []).find((x) => Math.round(x.cantilever_mm) === mm);
      return h("td", { class: "num" }, z ? cpmText(z.cpm) : "—");
    })));
  const flex = (e) => e.suite?.flex?.label ?? "—";
  return [
    ...zoneRows,
    h("tr", {}, h("th", { scope: "row" }, "Flex from the frequency"), entries.map((e) => h("td", { class: "num" }, flex(e)))),
    h("tr", {}, h("th", { scope: "row" }, "Buckling kickpoint, from the tip"), entries.map((e) => h("td", { class: "num" },
      e.suite?.buckling ? fmt("length", e.suite.buckling.max_deflection_from_tip_m) : "—"))),
    h("tr", {}, h("th", { scope: "row" }, "Static kickpoint, from the tip"), entries.map((e) => h("td", { class: "num" },
      e.suite?.static ? fmt("length", e.suite.static.max_deflection_from_tip_m) : "—"))),
  ];
}

const SWING_ROWS = [
  ["Head speed at impact", (s) => fmt("speed", fromApi.mph(s.impact.head_speed_mph))],
  ["Dynamic loft", (s) => `${s.impact.dynamic_loft_deg.toFixed(1)} °`],
  ["Lead deflection at impact", (s) => fmt("deflection", s.impact.lead_deflection_mm / 1e3)],
  ["Ball speed", (s) => fmt("speed", fromApi.mph(s.launch.ball_speed_mph))],
  ["Launch angle", (s) => `${s.launch.launch_deg.toFixed(1)} °`],
  ["Spin", (s) => `${Math.round(s.launch.spin_rpm).toLocaleString("en-US")} rpm`],
  ["Carry", (s) => fmt("distance", fromApi.yd(s.flight.carry_yd))],
];

// The flex charts the labels come from, once (the same standard as the cpm: issue 13 item 1).
function charts(entries) {
  const names = [...new Set(entries.map((e) => e.suite?.flex?.chart).filter(Boolean))];
  return names.length ? `; flex on chart ${names.map((n) => `“${n}”`).join(", ")}` : "";
}

function swingRows(entries) {
  return SWING_ROWS.map(([label, get]) => h("tr", {}, h("th", { scope: "row" }, label),
    entries.map((e) => h("td", { class: "num" }, e.swing ? get(e.swing) : "—"))));
}

async function drawProfiles(entries) {
  const traces = entries.filter((e) => e.latest?.points?.length).map((e, i) => ({
    type: "scatter", mode: "lines+markers", name: e.shaft.name, line: { color: PALETTE[i % PALETTE.length], width: 2 },
    x: show("position", e.latest.points.map((p) => p.position_mm / 1e3)),
    y: show("ei", e.latest.points.map((p) => p.ei_nm2)),
  }));
  await plot("sheet-ei-chart", traces, {
    xaxis: { title: { text: axisTitle("Distance from tip", "position") } },
    yaxis: { title: { text: axisTitle("EI", "ei") } },
    margin: { t: 10, r: 10, b: 45, l: 60 }, legend: { orientation: "h", y: -0.25 },
  }, { staticPlot: true });
}

export async function render(container) {
  const ids = (hashQuery().ids ?? "").split(",").map((s) => s.trim()).filter(Boolean).slice(0, MAX_SHAFTS);
  if (!ids.length) {
    replaceChildren(container, errorPanel({ message: "No shaft chosen: open a sheet from a shaft's page or from Compare." }));
    return;
  }
  // Drawn again on the same address (a unit switch), the sheet reuses what it loaded and swung.
  const kept = keptFor("sheet", window.location.hash);
  let entries = kept.entries;
  if (!entries) {
    replaceChildren(container, loading("Preparing the fitting sheet (lab tests and a robot swing per shaft)…"));
    try {
      entries = await Promise.all(ids.map(loadOne));
    } catch (err) {
      replaceChildren(container, errorPanel(err));
      return;
    }
    kept.entries = entries;
  }
  const names = entries.map((e) => e.shaft.name);
  const title = entries.length === 1 ? `Fitting sheet: ${names[0]}` : `Fitting sheet: ${names.join(" vs ")}`;
  const printButton = h("button", { type: "button", class: "primary", id: "sheet-print" }, "Print");
  printButton.addEventListener("click", () => window.print());
  const head = h("tr", {}, h("th", { scope: "col" }, ""), names.map((n) => h("th", { scope: "col", class: "num" }, n)));
  const table = (id, caption, rows) => h("table", { class: "data sheet-table", id },
    h("caption", {}, caption), h("thead", {}, head.cloneNode(true)), h("tbody", {}, rows));
  const standard = entries.map((e) => e.suite?.standard?.name).filter(Boolean);
  const swingErrors = entries.filter((e) => e.swingError).map((e) => `${e.shaft.name}: ${e.swingError.message}`);
  replaceChildren(container,
    h("div", { class: "sheet", id: "fitting-sheet" },
      h("div", { class: "toolbar no-print" }, h("p", { class: "grow muted" },
        "One page per sheet on A4 or Letter; the browser's print dialog can save it as PDF."), printButton),
      h("header", { class: "sheet-head" }, h("h1", {}, title),
        h("p", { class: "muted" }, `Printed ${new Date().toISOString().slice(0, 16).replace("T", " ")} UTC · units: `
          + `${unit("length")}, ${unit("mass")}, ${unit("frequency")}, ${unit("speed")}, ${unit("distance")}`
          + (standard.length ? ` · lab standard “${[...new Set(standard)].join(", ")}”` : ""))),
      h("div", { class: "sheet-chart" }, h("h2", {}, "EI profile (latest measurement)"),
        h("div", { id: "sheet-ei-chart", class: "chart", role: "img", "aria-label": "EI profile chart" })),
      h("div", { class: "sheet-grid" },
        h("div", {}, table("sheet-identity", "Shaft", identityRow(entries)),
          table("sheet-lab", `Lab tests (predicted)${charts(entries)}`, labRows(entries))),
        table("sheet-swing", `Robot swing: golfer “${GOLFER}”, the shaft's club`, swingRows(entries))),
      swingErrors.length ? h("p", { class: "muted" }, `Swing not available: ${swingErrors.join("; ")}`) : null));
  await drawProfiles(entries);
  container.querySelector("#fitting-sheet").dataset.ready = "true";
}
