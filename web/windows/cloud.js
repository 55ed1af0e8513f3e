// The 3-D view window: the point cloud of /ws/v1/cloud with the arm, the tool tip, the nearest
// surface and the camera frustum (web/lib/cloud_scene.js), preset views, a legend and rates.
// Decisions live in web/lib/cloud_view.js (tested under node); this file is the DOM around them.
import {colourAt, cssGradient, selectColormap} from '../colormap.js';
import {CloudDecoder} from '../lib/cloud_decoder.js';
import {CloudScene, SCENE_COLOURS} from '../lib/cloud_scene.js';
import {CloudSocket} from '../lib/cloud_socket.js';
import {RateCounter} from '../lib/rate_counter.js';
import {
  capacityFor, cloudBounds, cloudStaleAfterMs, colourTable, fillDistanceColours, formatBytesPerSecond,
  formatCount, formatRate, norm, overlayRange, pickFrame, readCloudHeader, sceneModel,
  subtract, translationOf,
} from '../lib/cloud_view.js';

export const WINDOW = {id: 'cloud', title: '3-D view'};

const hex = (value) => `#${value.toString(16).padStart(6, '0')}`;

function element(tag, className, text) {
  const node = document.createElement(tag);
  if (className) node.className = className;
  if (text !== undefined) node.textContent = text;
  return node;
}

function setText(node, text) {
  if (node.textContent !== text) node.textContent = text;
}

function legendItem(colour, text, {line = false} = {}) {
  const item = element('li', 'cloud-legend-item');
  const swatch = element('span', line ? 'cloud-swatch cloud-swatch-line' : 'cloud-swatch');
  swatch.style.setProperty('--swatch', colour);
  swatch.setAttribute('aria-hidden', 'true');
  const label = element('span', 'cloud-legend-text', text);
  item.append(swatch, label);
  return {item, swatch, label};
}

function readStored(key) {
  try {
    return localStorage.getItem(key);
  } catch {
    return null;
  }
}

function writeStored(key, value) {
  try {
    localStorage.setItem(key, value);
  } catch {
    // storage refused (private mode, quota): the choice lasts for this page only
  }
}

export function mountWindow(root, ctx) {
  const onOptional = (event, fn) => {
    try {
      return ctx.on(event, fn);
    } catch {
      return null;  // a shell without that event: the back-off still reconnects
    }
  };
  root.classList.add('cloud-window');
  const toolbar = element('div', 'cloud-toolbar');
  toolbar.setAttribute('role', 'toolbar');
  toolbar.setAttribute('aria-label', '3-D view controls');
  const presetButtons = {};
  for (const [name, text] of [['camera', 'Camera view'], ['side', 'Side'], ['top', 'Top']]) {
    const button = element('button', 'cloud-preset', text);
    button.type = 'button';
    button.dataset.preset = name;
    button.setAttribute('aria-label', `${text}${name === 'camera' ? '' : ' view'} of the cloud`);
    button.addEventListener('click', () => applyPreset(name));
    presetButtons[name] = button;
    toolbar.append(button);
  }
  const colourLabel = element('label', 'cloud-colour-label', 'Colour by ');
  const colourSelect = element('select', 'cloud-colour');
  colourSelect.name = 'cloud-colour';
  for (const [value, text] of [['distance', 'distance to the tool'], ['image', 'image colour']]) {
    const option = element('option', '', text);
    option.value = value;
    colourSelect.append(option);
  }
  colourLabel.append(colourSelect);
  toolbar.append(colourLabel);
  // Detail: auto = full with a GPU, thin where WebGL runs in software (isSoftwareRenderer); kept
  // per browser, `?cloud=full|thin|auto` for a link. The thin link always means thin.
  const detailLabel = element('label', 'cloud-colour-label', 'Detail ');
  const detailSelect = element('select', 'cloud-detail');
  detailSelect.name = 'cloud-detail';
  for (const [value, text] of [['auto', 'auto'], ['full', 'every pixel'], ['thin', 'every 4th pixel']]) {
    const option = element('option', '', text);
    option.value = value;
    detailSelect.append(option);
  }
  detailLabel.append(detailSelect);
  toolbar.append(detailLabel);
  const DETAIL_KEY = 'rovdepth.cloud.detail';
  const detailFromUrl = new URLSearchParams(location.search).get('cloud');
  let detail = ['auto', 'full', 'thin'].includes(detailFromUrl) ? detailFromUrl :
                                                                   (readStored(DETAIL_KEY) ?? 'auto');
  if (!['auto', 'full', 'thin'].includes(detail)) detail = 'auto';
  if (detailFromUrl === detail) writeStored(DETAIL_KEY, detail);  // outlives the shell's URL edits
  detailSelect.value = detail;

  const stage = element('div', 'cloud-stage');
  const lineLabel = element('div', 'cloud-line-label');
  const lineValue = element('span', 'cloud-line-value');
  const lineQualifier = element('span', 'cloud-line-qualifier');
  lineLabel.append(lineValue, lineQualifier);
  lineLabel.hidden = true;
  const message = element('div', 'cloud-message', 'Connecting to the cloud…');
  message.setAttribute('role', 'status');

  const footer = element('div', 'cloud-footer');
  const stats = element('p', 'cloud-stats', '—');
  stats.setAttribute('aria-live', 'off');
  const note = element('p', 'cloud-note', '\u00a0');
  note.style.visibility = 'hidden';
  // The legend folds away: in the control layout the window is short and the cloud needs room.
  const legendBox = element('details', 'cloud-legend-box');
  const legendSummary = element('summary', 'cloud-legend-summary', 'Legend');
  const legend = element('ul', 'cloud-legend');
  legend.setAttribute('aria-label', 'What the 3-D view draws');
  legendBox.append(legendSummary, legend);
  const legendCloud = legendItem('transparent', 'Cloud: distance to the tool');
  const legendBar = element('span', 'cloud-legend-bar');
  legendBar.setAttribute('aria-hidden', 'true');
  const legendRange = element('span', 'cloud-legend-range');
  legendCloud.item.append(legendBar, legendRange);
  legendCloud.swatch.remove();
  const legendArm = legendItem(hex(SCENE_COLOURS.arm), 'Arm links and joints', {line: true});
  const legendTip = legendItem(hex(SCENE_COLOURS.tool), 'Tool tip (axes x red, y green, z blue)');
  const legendNearest = legendItem(hex(SCENE_COLOURS.nearest), 'Nearest surface point: —');
  const legendLine = legendItem(hex(SCENE_COLOURS.line), 'Line tip → nearest point, its length', {line: true});
  const legendFrustum = legendItem(hex(SCENE_COLOURS.frustum), 'Camera frustum', {line: true});
  legend.append(legendCloud.item, legendArm.item, legendTip.item, legendNearest.item, legendLine.item,
                legendFrustum.item);
  footer.append(stats, note, legendBox);
  root.append(toolbar, stage, footer);

  // ----------------------------------------------------------------------------- the scene
  let scene;
  try {
    scene = new CloudScene(stage, onRendered);
  } catch (error) {
    setText(message, `The 3-D view needs WebGL, which this browser did not give: ${error.message}`);
    stage.append(message);
    return {dispose() {}, resized() {}};
  }
  const canvas = scene.canvas;
  canvas.dataset.softwareRenderer = String(scene.softwareRenderer);
  // Thin for the thin link, a thin choice, or auto on a software renderer.
  const wantsThin = () =>
      Boolean(ctx.link?.thin) || detail === 'thin' || (detail === 'auto' && scene.softwareRenderer);
  canvas.classList.add('cloud-canvas');
  canvas.setAttribute('role', 'img');
  canvas.setAttribute('aria-label', 'Point cloud with the arm, the tool tip and the nearest surface');
  stage.append(lineLabel, message);

  let shown = null;        // {cloud, header, arrivedMs, model}
  let colourMode = 'distance';
  let cloudsDrawn = 0;
  let newCloudPending = false;
  let socketState = {state: 'connecting', text: 'Connecting to the cloud…'};
  let lastError = null;
  let table = null, tableKey = '';
  let decodeMs = null;
  const drawRate = new RateCounter(5000);
  let firstView = true;
  let statsWrittenMs = -Infinity;

  function colourInfo() {
    const range = overlayRange(ctx.params);
    const map = selectColormap(ctx.colormaps ?? null, range.map);
    return {range, map};
  }

  function recolour() {
    if (!shown || !scene.colourArray) return;
    const out = scene.colourArray;
    if (colourMode === 'image') {
      out.set(shown.cloud.rgb.subarray(0, 3 * shown.cloud.count));
    } else {
      const {range, map} = colourInfo();
      const key = `${map.name}|${JSON.stringify(map.stops)}`;
      if (key !== tableKey) {
        table = colourTable(map.stops, colourAt);
        tableKey = key;
      }
      fillDistanceColours(out, shown.cloud.distanceMm, shown.cloud.count, range.minMm, range.maxMm, table);
    }
    scene.markColours();
    updateLegend();
  }

  function updateLegend() {
    const {range, map} = colourInfo();
    if (colourMode === 'image') {
      setText(legendCloud.label, 'Cloud: image colour');
      legendBar.hidden = true;
      setText(legendRange, '');
    } else {
      setText(legendCloud.label, `Cloud: distance to the tool (${map.name})`);
      legendBar.hidden = false;
      legendBar.style.backgroundImage = cssGradient(map.stops, 'to right');
      const problems = [range.error, map.error].filter(Boolean).join('; ');
      setText(legendRange, `${Math.round(range.minMm)} mm … ${Math.round(range.maxMm)} mm${problems ? ` (${problems})` : ''}`);
    }
    const model = shown?.model;
    const fromHeader = model?.source !== 'telemetry';
    setText(legendArm.label, fromHeader ? 'Arm links: not sent by this server' : 'Arm links and joints');
    legendArm.item.classList.toggle('cloud-legend-absent', fromHeader);
    setText(legendFrustum.label, `Camera frustum (to ${Math.round(range.maxMm)} mm)`);
  }

  function remodel() {
    if (!shown) return;
    const {frame, matched} = pickFrame(shown.header.sequence, ctx.frameBySequence?.bind(ctx), ctx.frame);
    shown.model = sceneModel({header: shown.header, frame, matched});
    scene.setModel(shown.model, overlayRange(ctx.params).maxMm);
    // Hidden by visibility, not display: the stage keeps its height whether a note shows or not.
    note.style.visibility = shown.model.note === null ? 'hidden' : 'visible';
    setText(note, shown.model.note ?? '\u00a0');
    note.title = shown.model.note ?? '';
    updateLegend();
    updateLabels();
  }

  function onDecoded({cloud, decodeMs: ms, tag}) {
    decodeMs = ms;
    lastError = null;
    const {header, arrivedMs} = tag;
    scene.setCloud(cloud, capacityFor(header), header.baseFromCamera, header.decimation >= 4 ? 3 : 2);
    shown = {cloud, header, arrivedMs, model: null};
    recolour();
    remodel();
    if (firstView) {
      firstView = false;
      applyPreset('camera');
    }
    newCloudPending = true;
    scene.requestRender();
  }

  function onDecodeError(text) {
    lastError = text;
    updateLabels();
  }

  const decoder = new CloudDecoder(onDecoded, onDecodeError);

  function onCloud(buffer) {
    let header;
    try {
      header = readCloudHeader(buffer);
    } catch (error) {
      onDecodeError(`cloud message refused: ${error.message}`);
      return;
    }
    decoder.push(buffer, {header, arrivedMs: performance.now()});
  }

  let renders = 0;
  function onRendered() {
    renders++;
    canvas.dataset.renders = String(renders);
    if (newCloudPending) {
      newCloudPending = false;
      cloudsDrawn++;
      drawRate.add(performance.now());
    }
    canvas.dataset.pointsDrawn = String(scene.drawCount);
    canvas.dataset.pointsDecoded = String(shown?.cloud.count ?? 0);
    canvas.dataset.sequence = shown ? String(shown.header.sequence) : '';
    canvas.dataset.cloudsDrawn = String(cloudsDrawn);
    placeLineLabel();
    updateLabels();
  }

  function focusOfModel() {
    const model = shown?.model;
    if (!model) return {};
    const origin = translationOf(shown.header.baseFromCamera);
    if (model.toolTip && model.nearest) {
      const focus = model.nearest.point.map((c, k) => (c + model.toolTip[k]) / 2);
      const radius = Math.max(300, model.nearest.lengthMm, 0.6 * norm(subtract(model.toolTip, origin)));
      return {focus, radius};
    }
    if (model.toolTip) return {focus: model.toolTip, radius: Math.max(300, 0.6 * norm(subtract(model.toolTip, origin)))};
    const bounds = cloudBounds(shown.cloud.positionsMm, shown.cloud.count, shown.header.baseFromCamera);
    return bounds ? {focus: bounds.centre, radius: Math.min(bounds.radius, 1500)} : {};
  }

  function applyPreset(name) {
    if (!shown) return;
    const {focus, radius} = focusOfModel();
    if (scene.setPreset(name, {intrinsics: shown.model?.intrinsics ?? null, focus, radius})) {
      canvas.dataset.view = name;
      for (const [key, button] of Object.entries(presetButtons))
        button.setAttribute('aria-pressed', String(key === name));
    }
  }

  function placeLineLabel() {
    const near = shown?.model?.nearest;
    const at = scene.labelPosition;
    lineLabel.hidden = !(near && at);
    if (lineLabel.hidden) return;
    lineLabel.style.left = `${(at.x * 100).toFixed(2)}%`;
    lineLabel.style.top = `${(at.y * 100).toFixed(2)}%`;
  }

  // ------------------------------------------------------------- texts that age between clouds
  function updateLabels() {
    const now = performance.now();
    const thin = wantsThin();
    const ageMs = shown ? now - shown.arrivedMs : null;
    const stale = shown !== null && ageMs > cloudStaleAfterMs(thin);
    const trusted = ctx.safety ? ctx.safety.trusted !== false : true;
    const current = shown !== null && !stale && trusted && socketState.state === 'open';
    const near = shown?.model?.nearest;
    const length = near ? `${Math.round(near.lengthMm)} mm` : '—';
    // A distance that is not current says so in words, not only by its colour.
    setText(lineValue, length);
    setText(lineQualifier, current ? '' : ' not current');
    lineLabel.classList.toggle('not-current', !current);
    setText(legendNearest.label, near ?
        `Nearest surface point: ${length}${shown.model.frameSequence !== null ? ` (frame ${shown.model.frameSequence})` : ''}${current ? '' : ', not current'}` :
        'Nearest surface point: —');

    // The figures change once a second at most: each change repaints the page (in software,
    // headless), and rates over 5 s gain nothing from 10 Hz.
    if (now - statsWrittenMs >= 1000 || !stats.textContent.includes(shown ? `frame ${shown.header.sequence}` : 'no cloud')) {
      statsWrittenMs = now;
      writeStats(now, thin);
    }

    let overlay = null;
    if (socketState.state !== 'open') overlay = socketState.text;
    else if (!shown) overlay = 'Waiting for the first cloud…';
    if (stale) overlay = `${overlay ? overlay + ' ' : ''}The cloud shown is ${Math.floor(ageMs / 1000)} s old.`;
    if (lastError) overlay = `${overlay ? overlay + ' ' : ''}${lastError}`;
    message.hidden = overlay === null;
    setText(message, overlay ?? '');
    message.classList.toggle('cloud-message-signin', socketState.state === 'signin');
    root.dataset.cloudState = socketState.state;
    root.classList.toggle('cloud-stale', stale || (shown !== null && socketState.state !== 'open'));
  }

  function writeStats(now, thin) {
    const rates = ctx.meter?.rates?.();
    const parts = [
      `${formatCount(shown?.cloud.count)} points`,
      `${formatRate(drawRate.rate(now))} clouds drawn`,
      shown ? `frame ${shown.header.sequence}` : 'no cloud yet',
      `${formatBytesPerSecond(rates?.cloud)}`,
      thin ? (ctx.link?.thin ? 'thin link' : 'every 4th pixel') : 'full',
    ];
    if (decodeMs !== null) parts.push(`decoded in ${Math.round(decodeMs)} ms${decoder.inWorker ? ' (worker)' : ''}`);
    setText(stats, parts.join(' · '));
    stats.title = stats.textContent;
  }

  // --------------------------------------------------------------------------- wiring
  let lastRole = ctx.session?.role ?? null;
  const socket = new CloudSocket({
    pageUrl: document.baseURI,
    thin: wantsThin(),
    onCloud,
    onBytes: (n) => ctx.meter?.add?.('cloud', n),
    onState: (state) => {
      socketState = state;
      updateLabels();
    },
    probe: (method, path) => ctx.api.request(method, path),
  });

  detailSelect.addEventListener('change', () => {
    detail = detailSelect.value;
    writeStored(DETAIL_KEY, detail);
    socket.setThin(wantsThin());
    updateLabels();
  });

  colourSelect.addEventListener('change', () => {
    colourMode = colourSelect.value === 'image' ? 'image' : 'distance';
    recolour();
    scene.requestRender();
  });

  const unsubscribe = [
    ctx.on('link', (link) => {
      socket.setThin(wantsThin());
      updateLabels();
    }),
    ctx.on('session', (session) => {
      // Signed in or out: the socket's credentials are the old ones.
      const role = session?.role ?? null;
      if (role !== lastRole) socket.restart();
      lastRole = role;
    }),
    ctx.on('params', () => {
      recolour();
      remodel();
    }),
    ctx.on('frame', (frame) => {
      // The telemetry of the cloud's own frame may arrive after the cloud: take it then.
      if (shown && shown.model && !shown.model.matched && frame?.sequence === shown.header.sequence) remodel();
    }),
    ctx.on('safety', () => updateLabels()),
    ctx.on('tick', () => updateLabels()),
    // Beyond the contract (the shell's own events): a server back after a loss, new credentials.
    onOptional('connection', () => socket.reconnectNow()),
  ];

  legendBox.open = root.clientHeight === 0 || root.clientHeight >= 560;
  const observer = new ResizeObserver(() => scene.resize(stage.clientWidth, stage.clientHeight));
  observer.observe(stage);
  updateLegend();
  updateLabels();

  return {
    dispose() {
      unsubscribe.forEach((off) => off?.());
      observer.disconnect();
      socket.dispose();
      decoder.dispose();
      scene.dispose();
      root.replaceChildren();
      root.classList.remove('cloud-window', 'cloud-stale');
    },
    resized() {
      scene.resize(stage.clientWidth, stage.clientHeight);
    },
  };
}
