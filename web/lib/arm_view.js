// The joints window's side view of the arm: the origins of the telemetry's arm.frames (each a
// base_from_frame 4x4, row-major, mm) projected onto the x–z plane of the base frame, links
// drawn between consecutive origins. Pure: numbers in, SVG coordinates out.

/** Frame names in chain order (telemetry "arm"). */
export const CHAIN = Object.freeze(
    ['base', 'link1', 'link2', 'link3', 'link4', 'tilt_b', 'tilt_c', 'link5', 'tool']);
/**
 * Where joint i (0-based, as joints_deg) sits: DH joint i+1 turns about the z axis of frame i,
 * so J1 is at the base origin, J2 at link1's, … J5 (the wrist tilt the four-bar drives) at
 * link4's.
 */
export const JOINT_AT_FRAME = Object.freeze(['base', 'link1', 'link2', 'link3', 'link4']);

/**
 * The origins of arm.frames in the base frame: [{name, x, y, z}] (mm), or {error} when the
 * message does not carry a usable chain (what was wrong, for the window to say).
 */
export function chainOrigins(arm) {
  if (arm === null || arm === undefined) return {error: 'no arm pose in this frame'};
  const frames = arm.frames;
  if (!Array.isArray(frames) || frames.length < 2)
    return {error: 'arm.frames has fewer than 2 frames'};
  const origins = [];
  for (const [i, frame] of frames.entries()) {
    const m = frame?.base_from_frame;
    if (!Array.isArray(m) || m.length !== 16 || !m.every(Number.isFinite))
      return {error: `arm.frames[${i}].base_from_frame is not 16 finite numbers`};
    // Row-major: the translation is the last column.
    origins.push({name: String(frame.name ?? `#${i}`), x: m[3], y: m[7], z: m[11]});
  }
  return {origins};
}

/** A box (mm, x–z) around the origins, grown by `padMm`. */
export function boundsOf(origins, padMm = 100) {
  const xs = origins.map((o) => o.x);
  const zs = origins.map((o) => o.z);
  return {
    minX: Math.min(...xs) - padMm,
    maxX: Math.max(...xs) + padMm,
    minZ: Math.min(...zs) - padMm,
    maxZ: Math.max(...zs) + padMm,
  };
}

/**
 * The union of two boxes: the view only ever grows, so the drawing does not rescale (and hide
 * the motion) every time the arm moves.
 */
export function unionBounds(a, b) {
  if (!a) return b;
  if (!b) return a;
  return {
    minX: Math.min(a.minX, b.minX),
    maxX: Math.max(a.maxX, b.maxX),
    minZ: Math.min(a.minZ, b.minZ),
    maxZ: Math.max(a.maxZ, b.maxZ),
  };
}

/**
 * SVG coordinates of the origins in a width×height view (x to the right, z up, equal scale on
 * both axes, centred): {points: [{name, u, v}], scale (px per mm), toView(x, z)}.
 */
export function project(origins, bounds, width, height, marginPx = 16) {
  const spanX = Math.max(1, bounds.maxX - bounds.minX);
  const spanZ = Math.max(1, bounds.maxZ - bounds.minZ);
  const scale = Math.min((width - 2 * marginPx) / spanX, (height - 2 * marginPx) / spanZ);
  const offsetU = (width - spanX * scale) / 2;
  const offsetV = (height - spanZ * scale) / 2;
  const toView = (x, z) => ({
    u: offsetU + (x - bounds.minX) * scale,
    v: height - (offsetV + (z - bounds.minZ) * scale),
  });
  return {
    points: origins.map((o) => ({name: o.name, ...toView(o.x, o.z)})),
    scale,
    toView,
  };
}

/** The polyline's points attribute: "u1,v1 u2,v2 …" with 0.1 px resolution. */
export function polylinePoints(points) {
  return points.map((p) => `${p.u.toFixed(1)},${p.v.toFixed(1)}`).join(' ');
}

/** Which drawn origins carry a joint outside its limits: the frame names. */
export function framesOutsideLimits(outsideIndices) {
  if (!Array.isArray(outsideIndices)) return new Set();
  return new Set(outsideIndices.filter((i) => Number.isInteger(i) && JOINT_AT_FRAME[i])
                     .map((i) => JOINT_AT_FRAME[i]));
}

/** A tick spacing (mm) that gives about `count` grid lines over `span` mm: 1, 2 or 5 × 10^n. */
export function gridStep(spanMm, count = 6) {
  const raw = Math.max(spanMm, 1) / count;
  const power = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 5, 10]) if (m * power >= raw) return m * power;
  return 10 * power;
}
