// The swing model's warnings in the page's units.
//
// The API sends each warning twice, in the same order: `warnings` (text in fitters' units, for the CLI
// and API clients) and `warning_details` ({code, template, values}: the same wording with {name} where
// a figure goes, literal braces doubled, each value in SI with its units.js quantity); the wording has
// one source, app/physics/swing/warning_text.py.  A result stored before the details existed (a
// ranking kept in the database) shows its text.

import { fmt } from "./units.js";

function renderOne({ template, values = {} }) {
  return template.replace(/\{\{|\}\}|\{(\w+)\}/g, (match, name) => {
    if (match === "{{") return "{";
    if (match === "}}") return "}";
    const v = values[name];
    if (!v || v.unit !== "m" || typeof v.value !== "number") throw new Error(`warning value ${name} missing or not in m`);
    return fmt(v.quantity, v.value);
  });
}

/** The warnings of a swing's `golfer` entry or a ranking's `prediction`, in the page's units. */
export function warningTexts(result) {
  const texts = result?.warnings ?? [];
  const details = result?.warning_details;
  if (!Array.isArray(details) || details.length !== texts.length) return texts;
  return details.map((d, i) => {
    try {
      return renderOne(d);
    } catch {
      return texts[i]; // a quantity or shape this page does not know: the text as sent
    }
  });
}
