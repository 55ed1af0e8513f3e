// The 3-D view's three.js scene: one preallocated point buffer updated in place, the arm, the
// tool tip, the nearest surface point with a line to it, and the camera frustum, all in the
// arm's base frame {B} (why: web/lib/cloud_view.js). It renders only when asked (a new cloud,
// a moved view, a resize), never in a loop.
import {
  BufferAttribute, BufferGeometry, Color, Group, Line, LineBasicMaterial, LineSegments,
  LinearSRGBColorSpace, PerspectiveCamera, Points, PointsMaterial, Scene, Vector3, WebGLRenderer,
} from 'three';
import {OrbitControls} from 'three/addons/controls/OrbitControls.js';

import {
  add, axisOf, frustumCorners, grownCapacity, normalise, presetView, scale, translationOf,
} from './cloud_view.js';

// Colours as the bytes that reach the screen: the scene is drawn without colour management
// (linear output), so the distance map's sRGB stops land on screen as the overlay shows them.
const raw = (hex) => new Color().setHex(hex, LinearSRGBColorSpace);
export const SCENE_COLOURS = Object.freeze({
  background: 0x0b0f14, arm: 0xe6e6e6, joint: 0xe6e6e6, tool: 0xff4fd8, nearest: 0xffffff,
  line: 0xff4fd8, frustum: 0x8fa3bf, axes: [0xff6b6b, 0x6bff8f, 0x6bb8ff],
});
// Markers keep their size on screen (a 10 mm sphere vanishes in the top view from a metre away)
// and are drawn over the cloud: the pilot must see the tip even behind a surface.
const TIP_PX = 12, JOINT_PX = 8, NEAREST_PX = 10, AXIS_MM = 60;
const MAX_CHAIN = 16;
const ON_TOP = 10;

function marker(capacity, colour, sizePx) {
  const geometry = new BufferGeometry();
  geometry.setAttribute('position', new BufferAttribute(new Float32Array(3 * capacity), 3));
  geometry.setDrawRange(0, 0);
  const points = new Points(geometry, new PointsMaterial(
      {color: raw(colour), size: sizePx, sizeAttenuation: false, depthTest: false}));
  points.frustumCulled = false;
  points.renderOrder = ON_TOP;
  return points;
}

function placeMarkers(points, positions) {
  const attribute = points.geometry.getAttribute('position');
  positions.forEach((p, i) => attribute.setXYZ(i, p[0], p[1], p[2]));
  attribute.needsUpdate = true;
  points.geometry.setDrawRange(0, positions.length);
  points.visible = positions.length > 0;
}

// Whether WebGL runs on the CPU (SwiftShader, llvmpipe): a full cloud's million points then take
// the page's main thread for most of a second per cloud, starving the status poll (measured: 19
// status answers in 25 s instead of 100, CONNECTION LOST most of the time).
export function isSoftwareRenderer(gl) {
  try {
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    return /swiftshader|llvmpipe|softpipe|software/i.test(name);
  } catch {
    return false;
  }
}

export class CloudScene {
  /** @param {HTMLElement} host  the canvas goes in here; @param {() => void} onRendered */
  constructor(host, onRendered) {
    this.onRendered = onRendered;
    // preserveDrawingBuffer: drawn on demand, the last picture must stay readable (toDataURL,
    // a snapshot) until the next cloud; one copy per render is cheap at a few renders a second.
    this.renderer = new WebGLRenderer({antialias: false, powerPreference: 'low-power', preserveDrawingBuffer: true});
    this.renderer.outputColorSpace = LinearSRGBColorSpace;
    this.renderer.setPixelRatio(Math.min(2, globalThis.devicePixelRatio || 1));
    this.renderer.setClearColor(raw(SCENE_COLOURS.background), 1);
    this.canvas = this.renderer.domElement;
    host.append(this.canvas);
    this.softwareRenderer = isSoftwareRenderer(this.renderer.getContext());

    this.scene = new Scene();
    this.camera = new PerspectiveCamera(60, 4 / 3, 5, 50000);
    this.camera.position.set(0, 0, -1500);
    this.controls = null;
    this.up = null;

    // {C} inside {B}: one matrix (base_from_camera) for the cloud and the frustum.
    this.cameraGroup = new Group();
    this.cameraGroup.matrixAutoUpdate = false;
    this.scene.add(this.cameraGroup);

    this.capacity = 0;
    this.count = 0;
    this.pointsMaterial = new PointsMaterial({size: 2, sizeAttenuation: false, vertexColors: true});
    this.points = null;

    this.frustum = new LineSegments(new BufferGeometry(), new LineBasicMaterial({color: raw(SCENE_COLOURS.frustum)}));
    this.frustum.geometry.setAttribute('position', new BufferAttribute(new Float32Array(16 * 3), 3));
    this.frustum.visible = false;
    this.cameraGroup.add(this.frustum);

    this.arm = new Line(new BufferGeometry(), new LineBasicMaterial({color: raw(SCENE_COLOURS.arm)}));
    this.arm.geometry.setAttribute('position', new BufferAttribute(new Float32Array(MAX_CHAIN * 3), 3));
    this.arm.frustumCulled = false;
    this.arm.material.depthTest = false;
    this.arm.renderOrder = ON_TOP - 1;
    this.scene.add(this.arm);
    this.joints = marker(MAX_CHAIN, SCENE_COLOURS.joint, JOINT_PX);
    this.scene.add(this.joints);
    this.tip = marker(1, SCENE_COLOURS.tool, TIP_PX);
    this.scene.add(this.tip);
    const axesGeometry = new BufferGeometry();
    axesGeometry.setAttribute('position', new BufferAttribute(new Float32Array(6 * 3), 3));
    const axesColours = new Float32Array(6 * 3);
    SCENE_COLOURS.axes.forEach((hex, i) => {
      const c = raw(hex);
      for (const end of [0, 1]) axesColours.set([c.r, c.g, c.b], (2 * i + end) * 3);
    });
    axesGeometry.setAttribute('color', new BufferAttribute(axesColours, 3));
    this.toolAxes = new LineSegments(axesGeometry, new LineBasicMaterial({vertexColors: true}));
    this.toolAxes.visible = false;
    this.toolAxes.frustumCulled = false;
    this.toolAxes.material.depthTest = false;
    this.toolAxes.renderOrder = ON_TOP - 1;
    this.scene.add(this.toolAxes);

    this.nearest = marker(1, SCENE_COLOURS.nearest, NEAREST_PX);
    this.scene.add(this.nearest);
    this.nearestLine = new Line(new BufferGeometry(), new LineBasicMaterial({color: raw(SCENE_COLOURS.line)}));
    this.nearestLine.geometry.setAttribute('position', new BufferAttribute(new Float32Array(6), 3));
    this.nearestLine.visible = false;
    this.nearestLine.frustumCulled = false;
    this.nearestLine.material.depthTest = false;
    this.nearestLine.renderOrder = ON_TOP;
    this.scene.add(this.nearestLine);

    this.scheduled = 0;
    this.labelAnchor = null;  // {B} point whose screen position the line label follows
    this.labelPosition = null;
  }

  /** The OrbitControls take their orbit axis from camera.up when made: remade if up turns. */
  ensureControls(up) {
    const same = this.up && up[0] * this.up[0] + up[1] * this.up[1] + up[2] * this.up[2] > 0.9998;
    if (this.controls && same) return;
    this.up = up;
    this.camera.up.set(up[0], up[1], up[2]);
    const target = this.controls?.target.clone();
    this.controls?.dispose();
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.zoomToCursor = true;
    this.controls.screenSpacePanning = true;
    if (target) this.controls.target.copy(target);
    this.controls.addEventListener('change', () => this.requestRender());
  }

  /** Grows the point buffer only when a cloud needs more than it holds (a new geometry then). */
  ensureCapacity(needed) {
    const capacity = grownCapacity(this.capacity, needed);
    if (capacity === this.capacity && this.points) return;
    if (this.points) {
      this.cameraGroup.remove(this.points);
      this.points.geometry.dispose();
    }
    const geometry = new BufferGeometry();
    const position = new BufferAttribute(new Float32Array(3 * capacity), 3);
    const colour = new BufferAttribute(new Uint8Array(3 * capacity), 3, true);
    position.setUsage(35048);  // DYNAMIC_DRAW: rewritten every cloud
    colour.setUsage(35048);
    geometry.setAttribute('position', position);
    geometry.setAttribute('color', colour);
    geometry.setDrawRange(0, 0);
    this.points = new Points(geometry, this.pointsMaterial);
    // The buffer changes in place: a bounding sphere computed once would cull wrongly.
    this.points.frustumCulled = false;
    this.cameraGroup.add(this.points);
    this.capacity = capacity;
  }

  /** The colour bytes of the point buffer (3 a point) to fill, then markColours(). */
  get colourArray() {
    return this.points?.geometry.getAttribute('color').array ?? null;
  }

  /**
   * Copies a decoded cloud (positions in {C}) into the buffer; the caller fills the colours
   * next (colourArray) and calls markColours(). `capacity` = the points its grid can hold.
   */
  setCloud(cloud, capacity, baseFromCamera, pointSizePx) {
    this.ensureCapacity(Math.max(capacity, cloud.count));
    const geometry = this.points.geometry;
    const position = geometry.getAttribute('position');
    position.array.set(cloud.positionsMm.subarray(0, 3 * cloud.count));
    position.clearUpdateRanges();
    position.addUpdateRange(0, 3 * cloud.count);
    position.needsUpdate = true;
    geometry.setDrawRange(0, cloud.count);
    this.count = cloud.count;
    this.pointsMaterial.size = pointSizePx;
    this.setBaseFromCamera(baseFromCamera);
  }

  markColours() {
    const colour = this.points.geometry.getAttribute('color');
    colour.clearUpdateRanges();
    colour.addUpdateRange(0, 3 * this.count);
    colour.needsUpdate = true;
  }

  setBaseFromCamera(m) {
    this.cameraGroup.matrix.set(...m);
    this.cameraGroup.matrixWorldNeedsUpdate = true;
    this.baseFromCamera = Array.from(m);
    this.ensureControls(normalise(scale(axisOf(m, 1), -1)));
  }

  get drawCount() {
    return this.points ? this.points.geometry.drawRange.count : 0;
  }

  /** Arm, tool, nearest point and frustum from cloud_view's sceneModel(). */
  setModel(model, frustumDepthMm) {
    const chain = model.links.slice(0, MAX_CHAIN);
    const armPositions = this.arm.geometry.getAttribute('position');
    chain.forEach((p, i) => armPositions.setXYZ(i, p[0], p[1], p[2]));
    armPositions.needsUpdate = true;
    this.arm.geometry.setDrawRange(0, chain.length);
    this.arm.visible = chain.length >= 2;
    placeMarkers(this.joints, chain.slice(0, -1));  // the last origin is the tool tip, drawn apart
    placeMarkers(this.tip, model.toolTip ? [model.toolTip] : []);
    this.toolAxes.visible = model.toolAxes !== null;
    if (model.toolTip) {
      const axes = this.toolAxes.geometry.getAttribute('position');
      model.toolAxes.forEach((axis, i) => {
        const end = add(model.toolTip, scale(axis, AXIS_MM));
        axes.setXYZ(2 * i, ...model.toolTip);
        axes.setXYZ(2 * i + 1, ...end);
      });
      axes.needsUpdate = true;
    }

    const near = model.nearest;
    const withNearest = near !== null && model.toolTip !== null;
    placeMarkers(this.nearest, withNearest ? [near.point] : []);
    this.nearestLine.visible = withNearest;
    this.labelAnchor = null;
    if (withNearest) {
      const line = this.nearestLine.geometry.getAttribute('position');
      line.setXYZ(0, ...model.toolTip);
      line.setXYZ(1, ...near.point);
      line.needsUpdate = true;
      this.labelAnchor = scale(add(model.toolTip, near.point), 0.5);
    }

    if (model.baseFromCamera) this.setBaseFromCamera(model.baseFromCamera);
    this.frustum.visible = model.intrinsics !== null;
    if (model.intrinsics) {
      const {apex, corners} = frustumCorners(model.intrinsics, frustumDepthMm);
      const segments = [];
      for (let i = 0; i < 4; i++) segments.push(apex, corners[i], corners[i], corners[(i + 1) % 4]);
      const frustumPositions = this.frustum.geometry.getAttribute('position');
      segments.forEach((p, i) => frustumPositions.setXYZ(i, p[0], p[1], p[2]));
      frustumPositions.needsUpdate = true;
      this.frustum.geometry.computeBoundingSphere();
    }
    this.requestRender();
  }

  /** A preset view (cloud_view presetView) around `focus` (or the cloud's centre). */
  setPreset(name, {intrinsics, focus, radius}) {
    if (!this.baseFromCamera) return false;
    const view = presetView(name, {baseFromCamera: this.baseFromCamera, intrinsics, focus, radius});
    this.camera.fov = view.fovDeg;
    this.camera.position.set(...view.position);
    this.controls.target.set(...view.target);
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.requestRender();
    return true;
  }

  resize(width, height) {
    if (!(width > 0 && height > 0)) return;
    this.renderer.setSize(width, height, false);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  requestRender() {
    if (this.scheduled || this.disposed) return;
    this.scheduled = requestAnimationFrame(() => {
      this.scheduled = 0;
      this.render();
    });
  }

  render() {
    if (this.disposed) return;
    this.renderer.render(this.scene, this.camera);
    this.labelPosition = null;
    if (this.labelAnchor) {
      const v = new Vector3(...this.labelAnchor).project(this.camera);
      if (v.z > -1 && v.z < 1 && Math.abs(v.x) <= 1 && Math.abs(v.y) <= 1)
        this.labelPosition = {x: (v.x + 1) / 2, y: (1 - v.y) / 2};  // 0..1 of the canvas
    }
    this.onRendered();
  }

  /** Where the camera origin is, in {B}: for tests and the legend. */
  get cameraOrigin() {
    return this.baseFromCamera ? translationOf(this.baseFromCamera) : null;
  }

  dispose() {
    this.disposed = true;
    cancelAnimationFrame(this.scheduled);
    this.controls?.dispose();
    this.scene.traverse((object) => {
      object.geometry?.dispose();
      object.material?.dispose();
    });
    this.renderer.dispose();
    this.renderer.forceContextLoss();
    this.canvas.remove();
  }
}
