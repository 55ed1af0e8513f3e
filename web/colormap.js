// The distance colour map of the legend and the readout swatch. Its stops come from the
// project's shared/colormap.json (which the server's colouriser follows too), else from
// DEFAULT_STOPS (the same stops, built in, with
// a note on the legend that they could not be checked against the server's).
//
// A stop is {position, rgb}: position 0 is overlay.min_distance_mm (near), 1 is
// overlay.max_distance_mm (far); rgb is three 0..255 sRGB components. Between stops colours are
// interpolated linearly, per component, in sRGB, which is also what a CSS linear-gradient does,
// so the legend bar and colourAt() agree with each other and with a server doing the same.
// Distances are mapped as t = clamp((d - min) / (max - min), 0, 1).

/** Red (near) → yellow → green → cyan → blue (far), evenly spaced. */
export const DEFAULT_STOPS = Object.freeze([
  {position: 0.0, rgb: [255, 0, 0]},
  {position: 0.25, rgb: [255, 255, 0]},
  {position: 0.5, rgb: [0, 255, 0]},
  {position: 0.75, rgb: [0, 255, 255]},
  {position: 1.0, rgb: [0, 0, 255]},
]);

/** Where the project keeps the stops that the server's colouriser also uses. */
export const COLORMAP_URL = 'shared/colormap.json';

/**
 * Reads a colour map: an array of stops, or an object with a `stops` array (the layout of
 * shared/colormap.json).
 * Returns {stops, error}: the default stops with error null when absent, the default stops with a
 * message when present but malformed (the legend must then say it may not match the video).
 */
export function parseColormap(value) {
  if (value === undefined || value === null) return {stops: DEFAULT_STOPS, error: null};
  const bad = (why) => ({stops: DEFAULT_STOPS, error: `colour map ${why}`});
  if (!Array.isArray(value) && typeof value === 'object' && Array.isArray(value.stops))
    value = value.stops;
  if (!Array.isArray(value) || value.length < 2) return bad('must be an array of at least 2 stops');
  const stops = [];
  for (let i = 0; i < value.length; i++) {
    const stop = value[i];
    const position = stop?.position;
    const rgb = stop?.rgb;
    if (!Number.isFinite(position) || position < 0 || position > 1)
      return bad(`[${i}].position must be a number in 0 .. 1`);
    if (!Array.isArray(rgb) || rgb.length !== 3 ||
        !rgb.every((c) => Number.isFinite(c) && c >= 0 && c <= 255))
      return bad(`[${i}].rgb must be three numbers in 0 .. 255`);
    if (i > 0 && position <= stops[i - 1].position)
      return bad(`[${i}].position must be greater than the previous one`);
    stops.push({position, rgb: [...rgb]});
  }
  if (stops[0].position !== 0 || stops[stops.length - 1].position !== 1)
    return bad('must start at position 0 and end at position 1');
  return {stops, error: null};
}

/** Normalised position of a distance on the colour scale, clamped to 0 .. 1. */
export function scalePosition(distanceMm, minMm, maxMm) {
  if (!Number.isFinite(distanceMm) || !(maxMm > minMm)) return NaN;
  return Math.min(1, Math.max(0, (distanceMm - minMm) / (maxMm - minMm)));
}

/** The colour at normalised position t (0 .. 1) as [r, g, b], 0..255 (not rounded). */
export function colourAt(stops, t) {
  if (!(t > stops[0].position)) return [...stops[0].rgb];
  for (let i = 1; i < stops.length; i++) {
    const b = stops[i];
    if (t <= b.position) {
      const a = stops[i - 1];
      const u = (t - a.position) / (b.position - a.position);
      return a.rgb.map((c, k) => c + (b.rgb[k] - c) * u);
    }
  }
  return [...stops[stops.length - 1].rgb];
}

export function cssColour(rgb) {
  return `rgb(${rgb.map((c) => Math.round(c)).join(' ')})`;
}

/** A CSS linear-gradient() of the stops, near end first; `direction` like "to bottom". */
export function cssGradient(stops, direction) {
  const parts = stops.map((s) => `${cssColour(s.rgb)} ${(s.position * 100).toFixed(2)}%`);
  return `linear-gradient(${direction}, ${parts.join(', ')})`;
}
