// Plotly, loaded from our own server only when a view first draws a chart, so the Library
// paints without parsing the 4.8 MB bundle (the lab may be offline: never a CDN).

const PLOTLY_SRC = "/vendor/plotly.min.js";
let plotlyPromise = null;

export function loadPlotly() {
  if (window.Plotly) return Promise.resolve(window.Plotly);
  if (!plotlyPromise) {
    plotlyPromise = new Promise((resolve, reject) => {
      const script = document.createElement("script");
      script.src = PLOTLY_SRC;
      script.async = true;
      script.onload = () => resolve(window.Plotly);
      script.onerror = () => {
        plotlyPromise = null;
        reject(new Error("The chart library could not be loaded from the server."));
      };
      document.head.appendChild(script);
    });
  }
  return plotlyPromise;
}

export const PALETTE = ["#1f5fa8", "#d9731a", "#2e8b57", "#b03060", "#6a5acd", "#8b6b12", "#008b8b", "#555"];

function baseLayout(layout) {
  return {
    margin: { l: 70, r: 20, t: 40, b: 55 },
    font: { family: "system-ui, -apple-system, Segoe UI, sans-serif", size: 13 },
    legend: { orientation: "h", y: -0.22 },
    hovermode: "closest",
    paper_bgcolor: "rgba(0,0,0,0)",
    plot_bgcolor: "#fff",
    ...layout,
  };
}

/**
 * Draw (or redraw) a chart in the element with the given id.
 *
 * The element keeps Plotly's `data`, which the browser tests read.
 */
export async function plot(elementId, traces, layout = {}, config = {}) {
  const Plotly = await loadPlotly();
  const el = document.getElementById(elementId);
  if (!el) return null;
  await Plotly.react(el, traces, baseLayout(layout), {
    responsive: true,
    displaylogo: false,
    modeBarButtonsToRemove: ["lasso2d", "select2d"],
    ...config,
  });
  el.dataset.rendered = "true";
  return el;
}

export function purge(elementId) {
  const el = document.getElementById(elementId);
  if (el && window.Plotly) window.Plotly.purge(el);
}

/**
 * The model's EI(x) as a step function, for a "regions" profile (thesis Table 3).
 *
 * Measurement k holds, constant, over the band between the midpoints to its neighbours; the
 * first from the tip (x = 0), the last out to the butt (app/physics/profile.py, "regions").
 * With mapping "linear" the profile is the polyline through the points, held at the ends.
 *
 * @param {number[]} positionMm  Measurement positions from the tip, mm, increasing.
 * @param {number[]} eiNm2       EI at those positions, N m^2.
 * @param {number} lengthMm      Shaft length, mm (the last band ends there).
 * @param {string} mapping       "regions" or "linear".
 * @returns {{xMm: number[], eiNm2: number[]}}  Vertices to draw with line.shape "linear".
 */
export function modelProfile(positionMm, eiNm2, lengthMm, mapping = "regions") {
  const n = positionMm.length;
  if (!n) return { xMm: [], eiNm2: [] };
  const end = Math.max(lengthMm ?? positionMm[n - 1], positionMm[n - 1]);
  if (mapping === "linear") {
    return { xMm: [0, ...positionMm, end], eiNm2: [eiNm2[0], ...eiNm2, eiNm2[n - 1]] };
  }
  const xMm = [];
  const ei = [];
  let start = 0;
  for (let k = 0; k < n; k += 1) {
    const stop = k < n - 1 ? 0.5 * (positionMm[k] + positionMm[k + 1]) : end;
    xMm.push(start, stop);
    ei.push(eiNm2[k], eiNm2[k]);
    start = stop;
  }
  return { xMm, eiNm2: ei };
}

/** Evaluate the model EI at positions xMm (same mapping rules as modelProfile). */
export function modelEiAt(positionMm, eiNm2, xMm, mapping = "regions") {
  const n = positionMm.length;
  return xMm.map((x) => {
    if (mapping === "linear") {
      if (x <= positionMm[0]) return eiNm2[0];
      if (x >= positionMm[n - 1]) return eiNm2[n - 1];
      let k = 0;
      while (positionMm[k + 1] < x) k += 1;
      const f = (x - positionMm[k]) / (positionMm[k + 1] - positionMm[k]);
      return eiNm2[k] + f * (eiNm2[k + 1] - eiNm2[k]);
    }
    let k = 0;
    // A point exactly on an edge takes the butt-side band, as EIProfile.ei_at does.
    while (k < n - 1 && x >= 0.5 * (positionMm[k] + positionMm[k + 1])) k += 1;
    return eiNm2[k];
  });
}
