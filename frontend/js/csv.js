// Reading an EI-profile CSV in the page, for the preview chart before saving.
//
// The same forms as the server accepts (app/shafts/csv.py): "," or ";" (with ";" a decimal
// comma), UTF-8 BOM, blank lines, case-insensitive headers position_mm | position_in |
// position_m and ei_nm2 | ei_lbf_in2, an optional mass per length mass_g_per_in | mass_g_per_mm |
// mass_kg_per_m (the shaft's mass_profile at the EI positions), other columns ignored.  The server
// stays the judge: whatever this finds is shown as a preview warning, and Save sends the file unchanged.

import { MM_PER_IN, NM2_PER_LBF_IN2 } from "./units.js";

const POSITION_COLUMNS = { position_mm: (v) => v, position_in: (v) => v * MM_PER_IN, position_m: (v) => v * 1e3 };
const EI_COLUMNS = { ei_nm2: (v) => v, ei_lbf_in2: (v) => v * NM2_PER_LBF_IN2 };
// Mass per length -> kg/m (1 g/mm = 1 kg/m); at most 50 g/in as the server (MassPoint) takes.
const MASS_COLUMNS = { mass_g_per_in: (v) => v / MM_PER_IN, mass_g_per_mm: (v) => v, mass_kg_per_m: (v) => v };
const MASS_UNIT_WORDS = { mass_g_per_in: "g/in", mass_g_per_mm: "g/mm", mass_kg_per_m: "kg/m" };
const MAX_MASS_KG_PER_M = 50 / MM_PER_IN;
const NUMBER = /^[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?$/;
const DECIMAL_COMMA = /^[+-]?\d+,\d+(?:[eE][+-]?\d+)?$/;
// Plausibility, as app/physics/plausibility.py: EI within 1-1,000 N m^2, a profile reaching past 70 mm.
const EI_RANGE_NM2 = [1, 1000];
const MIN_REACH_MM = 70;
const UNIT_WORDS = { position_mm: "mm", position_in: "inches", position_m: "metres", ei_nm2: "N·m²", ei_lbf_in2: "lbf·in²" };

/** "; looks like lbf·in²: use the `ei_lbf_in2` header" when the other EI unit makes the number plausible. */
function eiHint(column, raw) {
  const other = Object.entries(EI_COLUMNS).filter(([name, f]) => name !== column && f(raw) >= EI_RANGE_NM2[0] && f(raw) <= EI_RANGE_NM2[1]);
  return other.length === 1 ? `; looks like ${UNIT_WORDS[other[0][0]]}: use the \`${other[0][0]}\` header` : "";
}

/**
 * Parse CSV text into points in the API's units.
 *
 * @param {string} text  The file's text.
 * @returns {{positionMm: number[], eiNm2: number[], massKgPerM: (number|null)[]|null, rows: object[], problems: object[], columns: object}}
 *   rows: one per data row {row, cells, positionMm, eiNm2, massKgPerM}; massKgPerM: the mass per
 *   length (kg/m) beside each point, null without a mass column; problems: {row, column, message}
 *   with row 1-based over data rows (header = row 0), as the API reports them.
 */
export function parseEiCsv(text) {
  const lines = text.replace(/^\uFEFF/, "").split(/\r\n|\n|\r/);
  const problems = [];
  const rows = [];
  let headerIndex = lines.findIndex((line) => line.trim() !== "");
  if (headerIndex < 0) {
    return { positionMm: [], eiNm2: [], massKgPerM: null, rows, problems: [{ row: null, column: null, message: "the file is empty" }], columns: {} };
  }
  const headerLine = lines[headerIndex];
  const sep = headerLine.includes(";") ? ";" : ",";
  const header = headerLine.split(sep).map((cell) => cell.trim());
  const lower = header.map((name) => name.toLowerCase());
  const posIdx = lower.findIndex((name) => name in POSITION_COLUMNS);
  const eiIdx = lower.findIndex((name) => name in EI_COLUMNS);
  if (posIdx < 0) problems.push({ row: 0, column: null, message: "no position column (position_mm, position_in or position_m) in the header" });
  if (eiIdx < 0) problems.push({ row: 0, column: null, message: "no EI column (ei_nm2 or ei_lbf_in2) in the header" });
  const massIdxs = lower.flatMap((name, i) => (name in MASS_COLUMNS ? [i] : []));
  if (massIdxs.length > 1) {
    problems.push({ row: 0, column: header[massIdxs[1]], message: `ambiguous mass per length: the header has both ${header[massIdxs[0]]} and ${header[massIdxs[1]]}` });
  }
  const massIdx = massIdxs.length === 1 ? massIdxs[0] : -1;
  const columns = { position: header[posIdx], ei: header[eiIdx], mass: massIdx >= 0 ? header[massIdx] : null, header };
  if (posIdx < 0 || eiIdx < 0) return { positionMm: [], eiNm2: [], massKgPerM: null, rows, problems, columns };

  const positionMm = [];
  const eiNm2 = [];
  const massKgPerM = massIdx >= 0 ? [] : null;
  let row = 0;
  for (const line of lines.slice(headerIndex + 1)) {
    if (line.trim() === "") continue;
    row += 1;
    const cells = line.split(sep).map((cell) => cell.trim());
    const entry = { row, cells, positionMm: null, eiNm2: null, massKgPerM: null };
    rows.push(entry);
    if (cells.length !== header.length) {
      problems.push({ row, column: null, message: `has ${cells.length} cells, the header has ${header.length}` });
      continue;
    }
    const pos = readNumber(cells[posIdx], sep);
    const ei = readNumber(cells[eiIdx], sep);
    if (pos === null) problems.push({ row, column: header[posIdx], message: `"${cells[posIdx]}" is not a number` });
    if (ei === null) problems.push({ row, column: header[eiIdx], message: `"${cells[eiIdx]}" is not a number` });
    if (pos === null || ei === null) continue;
    entry.positionMm = POSITION_COLUMNS[lower[posIdx]](pos);
    entry.eiNm2 = EI_COLUMNS[lower[eiIdx]](ei);
    if (massIdx >= 0) {
      // Every row needs its mass per length, as the server asks; a bad one leaves a gap in the chart.
      const mass = readNumber(cells[massIdx], sep);
      const words = MASS_UNIT_WORDS[lower[massIdx]];
      if (mass === null) problems.push({ row, column: header[massIdx], message: cells[massIdx] === "" ? "empty cell" : `"${cells[massIdx]}" is not a number` });
      else if (mass < 0) problems.push({ row, column: header[massIdx], message: `must be >= 0 ${words}, got ${mass}` });
      else if (MASS_COLUMNS[lower[massIdx]](mass) > MAX_MASS_KG_PER_M) problems.push({ row, column: header[massIdx], message: `${mass} ${words} is more than 50 g/in` });
      else entry.massKgPerM = MASS_COLUMNS[lower[massIdx]](mass);
      massKgPerM.push(entry.massKgPerM);
    }
    if (entry.eiNm2 <= 0) problems.push({ row, column: header[eiIdx], message: "EI must be greater than 0" });
    else if (entry.eiNm2 < EI_RANGE_NM2[0] || entry.eiNm2 > EI_RANGE_NM2[1]) {
      problems.push({ row, column: header[eiIdx], message: `EI ${entry.eiNm2.toPrecision(4)} N·m² is outside the physical range 1–1,000 N·m² of a golf shaft${eiHint(lower[eiIdx], ei)}` });
    }
    if (positionMm.length && entry.positionMm <= positionMm[positionMm.length - 1]) {
      problems.push({ row, column: header[posIdx], message: "positions must increase from tip to butt" });
    }
    positionMm.push(entry.positionMm);
    eiNm2.push(entry.eiNm2);
  }
  if (!row) problems.push({ row: null, column: null, message: "the file has a header but no data rows" });
  // A profile that ends within 70 mm of the tip is in another unit (the server's check too).
  const reach = positionMm.length ? positionMm[positionMm.length - 1] : null;
  if (reach !== null && reach < MIN_REACH_MM) {
    const raw = reach / POSITION_COLUMNS[lower[posIdx]](1);
    const fits = Object.entries(POSITION_COLUMNS).filter(([name, f]) => name !== lower[posIdx] && f(raw) >= MIN_REACH_MM && f(raw) <= 1300);
    const hint = fits.length === 1 ? `; looks like ${UNIT_WORDS[fits[0][0]]}: use the \`${fits[0][0]}\` header` : "";
    for (const r of rows.filter((x) => x.positionMm !== undefined)) {
      problems.push({ row: r.row, column: header[posIdx], message: `the whole profile would lie within ${reach.toPrecision(3)} mm of the tip${hint}` });
    }
  }
  return { positionMm, eiNm2, massKgPerM, rows, problems, columns };
}

function readNumber(cell, sep) {
  if (NUMBER.test(cell)) return Number(cell);
  if (sep === ";" && DECIMAL_COMMA.test(cell)) return Number(cell.replace(",", "."));
  return null;
}
