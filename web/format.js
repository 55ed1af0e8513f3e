// Number formatting for the pilot page. Distances arrive in millimetres; the page always shows
// millimetres first (the unit the pilot calls out) and a cm/m reading beside it.

/** "412 mm"; "—" when there is no number. */
export function formatMm(mm) {
  if (!Number.isFinite(mm)) return '—';
  return `${Math.round(mm)} mm`;
}

/** The same distance in the unit that reads best: "41.2 cm" below a metre, "1.50 m" above. */
export function formatReadable(mm) {
  if (!Number.isFinite(mm)) return '';
  if (Math.abs(mm) < 1000) return `${(mm / 10).toFixed(1)} cm`;
  return `${(mm / 1000).toFixed(2)} m`;
}

/** An age in seconds with one decimal ("0.8 s"), whole seconds from 10 s, minutes from 120 s. */
export function formatAge(ms) {
  if (!Number.isFinite(ms)) return '? s';
  const s = Math.max(0, ms) / 1000;
  if (s < 10) return `${s.toFixed(1)} s`;
  if (s < 120) return `${Math.round(s)} s`;
  return `${Math.round(s / 60)} min`;
}

/** A plain number with a fixed number of decimals, or "—". */
export function formatNumber(value, decimals) {
  return Number.isFinite(value) ? value.toFixed(decimals) : '—';
}
