// The 3-D view's decisions, free of the DOM, WebGL and sockets so that node can test them:
// the cloud header's geometry, which frames the arm and the nearest surface come from, the
// distance colouring, the preset views, the camera frustum, reconnect back-off and rates.
//
// The scene is drawn in the arm's base frame {B} (millimetres). The arm's frames arrive there
// already (telemetry arm.frames), the cloud arrives in the camera frame {C} and goes in whole
// with one matrix (base_from_camera) applied on the GPU, so no per-point work moves it, and the
// base stays put while the arm moves, which keeps the side and top views still between frames.
// Matrices are 16 numbers, row-major, as on the wire (shared/cloud.md, telemetry.schema.json).

export const CLOUD_PATH = 'ws/v1/cloud';

/** The control message (shared/cloud.md "Variants") for the thin-link switch. */
export function cloudControlMessage(thin) {
  return JSON.stringify({mode: thin ? 'thin' : 'full'});
}

/** Reconnect delays: 0.5 s, doubling, at most 10 s; `previousMs` null for the first failure. */
export function nextBackoffMs(previousMs) {
  if (!Number.isFinite(previousMs) || previousMs <= 0) return 500;
  return Math.min(10000, previousMs * 2);
}

/** The WebSocket URL of the cloud beside the page at `pageUrl` (ws: for http:, wss: for https:). */
export function cloudSocketUrl(pageUrl) {
  const url = new URL(CLOUD_PATH, pageUrl);
  url.protocol = url.protocol === 'https:' ? 'wss:' : 'ws:';
  url.search = '';
  url.hash = '';
  return url.href;
}

/**
 * What to tell the pilot when the socket closed without ever opening, from a status probe
 * ({ok, status, error} as ctx.api.request answers): {state, text}.
 */
export function describeRefusal(probe) {
  if (probe?.status === 401)
    return {state: 'signin', text: 'Sign in needed: this server shows the cloud only to a pilot or an observer.'};
  if (probe?.status === 403)
    return {state: 'refused', text: 'The server refused the cloud socket (403: origin or role not allowed).'};
  if (probe?.status === 429)
    return {state: 'refused', text: 'The server refused the cloud socket for now (429: too many attempts).'};
  if (probe?.ok)
    return {state: 'refused', text: 'The server answers but refused the cloud socket.'};
  return {state: 'lost', text: 'The server does not answer.'};
}

// ---------------------------------------------------------------------------------------------
// Small rigid-transform helpers (row-major 4x4). Only transforms of given frames, no kinematics.

export function isMatrix16(m) {
  return (Array.isArray(m) || ArrayBuffer.isView(m)) && m.length === 16 &&
      Array.prototype.every.call(m, Number.isFinite);
}

export function translationOf(m) {
  return [m[3], m[7], m[11]];
}

/** Column `j` (0 x, 1 y, 2 z) of the rotation: frame axis j expressed in the target frame. */
export function axisOf(m, j) {
  return [m[j], m[4 + j], m[8 + j]];
}

export function transformPoint(m, p) {
  return [
    m[0] * p[0] + m[1] * p[1] + m[2] * p[2] + m[3],
    m[4] * p[0] + m[5] * p[1] + m[6] * p[2] + m[7],
    m[8] * p[0] + m[9] * p[1] + m[10] * p[2] + m[11],
  ];
}

export function subtract(a, b) {
  return [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
}

export function add(a, b) {
  return [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
}

export function scale(a, s) {
  return [a[0] * s, a[1] * s, a[2] * s];
}

export function dot(a, b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

export function cross(a, b) {
  return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
}

export function norm(a) {
  return Math.hypot(a[0], a[1], a[2]);
}

export function normalise(a) {
  const n = norm(a);
  return n > 0 ? scale(a, 1 / n) : [0, 0, 0];
}

// ---------------------------------------------------------------------------------------------
// The cloud header (shared/cloud.md): the geometry the decoder does not hand back (grid,
// intrinsics, camera_from_rectified), for the frustum when telemetry has no `camera` yet.

export const CLOUD_HEADER_BYTES = 400;

/** Reads the header of a cloud message; throws an Error naming what is wrong. */
export function readCloudHeader(buffer) {
  const bytes = buffer instanceof Uint8Array ? buffer : new Uint8Array(buffer);
  if (bytes.byteLength < CLOUD_HEADER_BYTES)
    throw new Error(`a cloud message has at least ${CLOUD_HEADER_BYTES} bytes, this one ${bytes.byteLength}`);
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const magic = String.fromCharCode(bytes[0], bytes[1], bytes[2], bytes[3]);
  if (magic !== 'RDC1') throw new Error(`not a cloud message (magic "${magic}", expected "RDC1")`);
  const float64s = (offset, n) => Array.from({length: n}, (_, i) => view.getFloat64(offset + 8 * i, true));
  return {
    sequence: Number(view.getBigUint64(8, true)),
    count: view.getUint32(24, true),
    gridWidth: view.getUint16(28, true),
    gridHeight: view.getUint16(30, true),
    decimation: view.getUint16(32, true),
    fPx: view.getFloat64(40, true),
    cxPx: view.getFloat64(48, true),
    cyPx: view.getFloat64(56, true),
    cameraFromRectified: float64s(64, 9),
    baseFromCamera: float64s(136, 16),
    baseFromTool: float64s(264, 16),
  };
}

/** Points the buffer must hold for this header: every cell of its grid. */
export function capacityFor(header) {
  return header.gridWidth * header.gridHeight;
}

/** The buffer capacity after a cloud needing `needed` points: grown only when too small. */
export function grownCapacity(current, needed) {
  return needed > current ? needed : current;
}

// ---------------------------------------------------------------------------------------------
// Colour by distance: the overlay's map and range (web/colormap.js stops), as a lookup table.

// 1024 entries: a step of 1/1023 of the range (1.4 mm of 100 … 1500 mm), at most 1 of 255 in colour.
export const COLOUR_TABLE_SIZE = 1024;

/** An RGB table of `size` entries sampled along the stops, entry i at t = i / (size − 1). */
export function colourTable(stops, colourAt, size = COLOUR_TABLE_SIZE) {
  const table = new Uint8Array(3 * size);
  for (let i = 0; i < size; i++) {
    const rgb = colourAt(stops, i / (size - 1));
    for (let k = 0; k < 3; k++) table[3 * i + k] = Math.round(rgb[k]);
  }
  return table;
}

/**
 * Writes the colour of each of the first `count` distances into `out` (3 bytes a point):
 * t = clamp((d − min) / (max − min), 0, 1), as the overlay maps it.
 */
export function fillDistanceColours(out, distanceMm, count, minMm, maxMm, table) {
  const last = table.length / 3 - 1;
  const span = maxMm - minMm;
  const perMm = span > 0 ? last / span : 0;
  for (let i = 0; i < count; i++) {
    let index = Math.round((distanceMm[i] - minMm) * perMm);
    if (!(index > 0)) index = 0;  // also NaN
    else if (index > last) index = last;
    const j = 3 * i, t = 3 * index;
    out[j] = table[t];
    out[j + 1] = table[t + 1];
    out[j + 2] = table[t + 2];
  }
}

/**
 * The overlay's range and map from the parameter document (ctx.params): {minMm, maxMm, map,
 * error}; error names what is missing (then the defaults are used and the legend says so).
 */
export function overlayRange(params) {
  const overlay = params?.overlay;
  const min = overlay?.min_distance_mm, max = overlay?.max_distance_mm;
  const map = typeof overlay?.colormap === 'string' ? overlay.colormap : undefined;
  if (Number.isFinite(min) && Number.isFinite(max) && max > min)
    return {minMm: min, maxMm: max, map, error: null};
  return {minMm: 100, maxMm: 1500, map,
          error: 'overlay range unknown (no parameters yet): 100 … 1500 mm shown'};
}

// ---------------------------------------------------------------------------------------------
// What the scene shows besides the cloud, and where it comes from.

/**
 * Chooses the telemetry frame for a cloud: the frame of the same sequence if still kept,
 * else the latest one. {frame, matched}.
 */
export function pickFrame(sequence, frameBySequence, latest) {
  const same = Number.isInteger(sequence) && frameBySequence ? frameBySequence(sequence) : null;
  if (same) return {frame: same, matched: true};
  return {frame: latest ?? null, matched: false};
}

/** Camera intrinsics from telemetry `camera`, else from the cloud header; null when neither. */
export function cameraIntrinsics(camera, header) {
  const fromTelemetry = camera && ['f_px', 'cx_px', 'cy_px', 'width_px', 'height_px'].every(
      (k) => Number.isFinite(camera[k]) && (k === 'cx_px' || k === 'cy_px' || camera[k] > 0));
  if (fromTelemetry) {
    const r = Array.isArray(camera.camera_from_rectified) && camera.camera_from_rectified.length === 9 &&
        camera.camera_from_rectified.every(Number.isFinite) ? camera.camera_from_rectified : IDENTITY3;
    return {fPx: camera.f_px, cxPx: camera.cx_px, cyPx: camera.cy_px, widthPx: camera.width_px,
            heightPx: camera.height_px, cameraFromRectified: r, source: 'telemetry'};
  }
  if (header && header.fPx > 0 && header.gridWidth > 0 && header.gridHeight > 0) {
    // The grid's cells are every `decimation`-th pixel: the image spans grid × decimation.
    return {fPx: header.fPx, cxPx: header.cxPx, cyPx: header.cyPx,
            widthPx: header.gridWidth * header.decimation, heightPx: header.gridHeight * header.decimation,
            cameraFromRectified: header.cameraFromRectified, source: 'cloud header'};
  }
  return null;
}

const IDENTITY3 = Object.freeze([1, 0, 0, 0, 1, 0, 0, 0, 1]);

/**
 * The camera frustum in {C}: the apex and the four image corners unprojected to rectified
 * depth `depthMm`, rotated by camera_from_rectified (as the decoder places the points).
 * Corners in the order top-left, top-right, bottom-right, bottom-left of the image.
 */
export function frustumCorners(intrinsics, depthMm) {
  const {fPx, cxPx, cyPx, widthPx, heightPx, cameraFromRectified: r} = intrinsics;
  const corner = (u, v) => {
    const x = (u - cxPx) * depthMm / fPx, y = (v - cyPx) * depthMm / fPx, z = depthMm;
    return [r[0] * x + r[1] * y + r[2] * z, r[3] * x + r[4] * y + r[5] * z, r[6] * x + r[7] * y + r[8] * z];
  };
  return {apex: [0, 0, 0],
          corners: [corner(0, 0), corner(widthPx, 0), corner(widthPx, heightPx), corner(0, heightPx)]};
}

/**
 * Everything drawn besides the cloud, in {B}: {source, note, links: [[x,y,z]...] (the chain's
 * origins, base first; empty without arm.frames), toolTip, toolAxes, baseFromCamera,
 * intrinsics, nearest: {point, lengthMm, distanceMm} | null, frameSequence, matched}.
 * `header` is readCloudHeader's answer for the cloud shown; `frame` the telemetry frame chosen.
 */
export function sceneModel({header, frame, matched}) {
  const armFrames = Array.isArray(frame?.arm?.frames) ?
      frame.arm.frames.filter((f) => isMatrix16(f?.base_from_frame)) : [];
  const telemetryCamera = isMatrix16(frame?.camera?.base_from_camera) ? frame.camera : null;
  const fromTelemetry = armFrames.length >= 2 && telemetryCamera !== null;
  const baseFromCamera = telemetryCamera ? telemetryCamera.base_from_camera : header?.baseFromCamera ?? null;
  const tool = armFrames.find((f) => f.name === 'tool') ?? armFrames[armFrames.length - 1];
  // Without arm.frames: the cloud's own tool pose, unless the nearest point comes from another
  // frame, whose tool pose the line must start from (its length is that frame's distance).
  const frameTool = isMatrix16(frame?.tool_pose?.base_from_tool) ? frame.tool_pose.base_from_tool : null;
  const baseFromTool = fromTelemetry ? tool.base_from_frame :
      (!matched && frameTool) ? frameTool : header?.baseFromTool ?? null;
  const links = fromTelemetry ? armFrames.map((f) => translationOf(f.base_from_frame)) : [];
  const linkNames = fromTelemetry ? armFrames.map((f) => String(f.name ?? '')) : [];
  const toolTip = baseFromTool ? translationOf(baseFromTool) : null;
  const toolAxes = baseFromTool ? [axisOf(baseFromTool, 0), axisOf(baseFromTool, 1), axisOf(baseFromTool, 2)] : null;

  let nearest = null;
  const surface = frame?.nearest_surface;
  if (baseFromCamera && toolTip && Array.isArray(surface?.point_in_camera_mm) &&
      surface.point_in_camera_mm.length === 3 && surface.point_in_camera_mm.every(Number.isFinite)) {
    const point = transformPoint(baseFromCamera, surface.point_in_camera_mm);
    nearest = {point, lengthMm: norm(subtract(point, toolTip)),
               distanceMm: Number.isFinite(surface.distance_mm) ? surface.distance_mm : null};
  }
  const sequence = Number.isInteger(frame?.sequence) ? frame.sequence : null;
  let note = fromTelemetry ? null :
      'Arm links not sent by this server yet: tool tip and camera drawn from the cloud header.';
  if (frame && !matched && header && sequence !== null && sequence !== header.sequence)
    note = `${note ? note + ' ' : ''}Nearest surface from frame ${sequence}, the cloud is frame ${header.sequence}.`;
  if (!frame) note = `${note ? note + ' ' : ''}No telemetry yet: no nearest surface.`;
  return {
    source: fromTelemetry ? 'telemetry' : 'cloud header',
    note,
    links,
    linkNames,
    toolTip,
    toolAxes,
    baseFromCamera,
    intrinsics: cameraIntrinsics(telemetryCamera, header),
    nearest,
    frameSequence: sequence,
    matched,
  };
}

// ---------------------------------------------------------------------------------------------
// Preset views. "Up" on screen is the camera image's up (−y of {C}) expressed in {B}, so the
// camera view has no roll and the side and top views agree with what the overlay shows.

/** Centre and radius of a cloud (in {C}, `count` points) in {B}, from every `stride`-th point. */
export function cloudBounds(positionsMm, count, baseFromCamera, stride = 64) {
  if (!(count > 0)) return null;
  const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
  const step = Math.max(1, Math.min(stride, Math.floor(count / 16) || 1));
  for (let i = 0; i < count; i += step) {
    const p = transformPoint(baseFromCamera, [positionsMm[3 * i], positionsMm[3 * i + 1], positionsMm[3 * i + 2]]);
    for (let k = 0; k < 3; k++) {
      if (p[k] < min[k]) min[k] = p[k];
      if (p[k] > max[k]) max[k] = p[k];
    }
  }
  return {centre: scale(add(min, max), 0.5), radius: Math.max(1, norm(subtract(max, min)) / 2)};
}

export const PRESETS = Object.freeze(['camera', 'side', 'top']);

/**
 * A preset view: {position, target, up, fovDeg} in {B}.
 * `camera` looks out of the camera along its optical axis with its vertical field of view;
 * `side` looks across the optical axis from the camera's right; `top` looks down along the
 * image's up axis. Both look at `focus` (the tool tip and the nearest point's midpoint, or the
 * cloud's centre) from far enough to hold `radius`.
 */
export function presetView(name, {baseFromCamera, intrinsics, focus, radius}) {
  const origin = translationOf(baseFromCamera);
  const forward = normalise(axisOf(baseFromCamera, 2));
  const up = normalise(scale(axisOf(baseFromCamera, 1), -1));
  const right = normalise(axisOf(baseFromCamera, 0));
  const fovDeg = intrinsics && intrinsics.fPx > 0 && intrinsics.heightPx > 0 ?
      2 * Math.atan(intrinsics.heightPx / 2 / intrinsics.fPx) * 180 / Math.PI : 60;
  const target = focus ?? add(origin, scale(forward, 1000));
  const reach = Math.max(300, 2.2 * (radius ?? 500));
  if (name === 'camera') {
    const ahead = Math.max(100, dot(subtract(target, origin), forward));
    return {position: origin, target: add(origin, scale(forward, ahead)), up, fovDeg};
  }
  if (name === 'side') return {position: add(target, scale(right, reach)), target, up, fovDeg: 50};
  if (name === 'top') {
    // Straight down along `up` is the orbit's pole; a hair towards the camera keeps it defined,
    // with the camera's forward pointing up the screen.
    const position = add(add(target, scale(up, reach)), scale(forward, -reach * 1e-3));
    return {position, target, up, fovDeg: 50};
  }
  throw new Error(`unknown preset view "${name}" (expected one of ${PRESETS.join(', ')})`);
}

// ---------------------------------------------------------------------------------------------
// Formatting.

/** "1 067 051" (thin spaces are not needed: a plain space groups thousands). */
export function formatCount(n) {
  if (!Number.isFinite(n)) return '—';
  return Math.round(n).toString().replace(/\B(?=(\d{3})+(?!\d))/g, ' ');
}

/** "0.5/s", "12/s". */
export function formatRate(perSecond) {
  if (!Number.isFinite(perSecond)) return '—';
  return perSecond < 10 ? `${perSecond.toFixed(1)}/s` : `${Math.round(perSecond)}/s`;
}

/** "34.1 kB/s", "1.2 MB/s". */
export function formatBytesPerSecond(bytes) {
  if (!Number.isFinite(bytes)) return '—';
  if (bytes < 1000) return `${Math.round(bytes)} B/s`;
  if (bytes < 1e6) return `${(bytes / 1000).toFixed(1)} kB/s`;
  return `${(bytes / 1e6).toFixed(2)} MB/s`;
}

/** How old a cloud may get before the view says so: thin comes at 1 Hz, full as fast as it decodes. */
export function cloudStaleAfterMs(thin) {
  return thin ? 3500 : 3000;
}
