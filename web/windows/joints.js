// The joints window: the five joint angles (those outside their limits flagged), the tool tip in
// the base frame, and a side view of the arm drawn from the telemetry's arm.frames (x–z plane
// of the base frame). Everything greys out with the words NOT CURRENT when the safety verdict
// does not trust the data: an old pose must not look like the arm now.

import {make, setAttr, setClass, setText} from '../dom.js';
import {boundsOf, chainOrigins, framesOutsideLimits, gridStep, polylinePoints, project, unionBounds} from '../lib/arm_view.js';

export const WINDOW = {id: 'joints', title: 'Joints'};
const SVG = 'http://www.w3.org/2000/svg';
const VIEW_W = 400;
const VIEW_H = 300;

function svg(tag, attrs = {}) {
  const element = document.createElementNS(SVG, tag);
  for (const [name, value] of Object.entries(attrs)) element.setAttribute(name, String(value));
  return element;
}

function signed(value, decimals) {
  // A real minus sign: the hyphen is easy to miss at a distance.
  return Number.isFinite(value) ? value.toFixed(decimals).replace('-', '−') : '—';
}

export function mountWindow(root, ctx) {
  root.classList.add('joints-window');

  const tables = make('div', 'joints-tables');
  const jointsTitle = make('h2', '', 'Joints ');
  jointsTitle.append(make('span', 'h2-sub', 'deg'));
  const table = make('table', 'joints');
  const body = document.createElement('tbody');
  table.append(body);
  const none = make('p', 'joints-none', 'no joint data');
  const toolTitle = make('h2', '', 'Tool tip ');
  toolTitle.append(make('span', 'h2-sub', 'mm, base frame'));
  const tool = make('dl', 'tool');
  const toolCells = ['x', 'y', 'z'].map((axis) => {
    const row = make('div');
    const value = make('dd', '', '—');
    value.dataset.axis = axis;
    row.append(make('dt', '', axis), value);
    tool.append(row);
    return value;
  });
  tables.append(jointsTitle, table, none, toolTitle, tool);

  const side = make('figure', 'arm-side');
  const picture = svg('svg', {
    'viewBox': `0 0 ${VIEW_W} ${VIEW_H}`,
    'role': 'img',
    'aria-label': 'Side view of the arm',
    'preserveAspectRatio': 'xMidYMid meet',
  });
  const grid = svg('g', {class: 'arm-grid'});
  const chain = svg('polyline', {class: 'arm-chain', points: ''});
  const joints = svg('g', {class: 'arm-joints'});
  const tip = svg('circle', {class: 'arm-tip', r: 7, cx: -100, cy: -100});
  picture.append(grid, chain, joints, tip);
  const caption = make('figcaption', 'arm-caption', 'Side view (x–z plane of the base frame)');
  const state = make('p', 'arm-state', 'no arm data yet');
  side.append(picture, caption, state);
  root.append(tables, side);

  let bounds = null;
  let gridFor = '';

  function drawTables() {
    const status = ctx.status ?? {};
    const degrees = Array.isArray(status.joints_deg) ? status.joints_deg : [];
    const outside =
        new Set(Array.isArray(status.joints_outside_limits) ? status.joints_outside_limits : []);
    setClass(table, 'empty', degrees.length === 0);
    none.hidden = degrees.length > 0;
    const rows = body.rows;
    while (rows.length > degrees.length) body.deleteRow(-1);
    degrees.forEach((deg, i) => {
      if (i >= rows.length) {
        const row = body.insertRow();
        const head = make('th', '', `J${i + 1}`);
        head.scope = 'row';
        row.append(head, make('td'), make('td', 'joint-flag'));
      }
      const row = rows[i];
      setText(row.cells[1], `${signed(deg, 1)}°`);
      setText(row.cells[2], outside.has(i) ? 'LIMIT' : '');
      setClass(row, 'outside', outside.has(i));
    });
    const position = status.tool_in_base?.position_mm;
    const xyz = Array.isArray(position) ? position : [];
    toolCells.forEach((cell, i) => setText(cell, signed(xyz[i], 1)));
  }

  function drawGrid() {
    const key = JSON.stringify(bounds);
    if (key === gridFor) return;
    gridFor = key;
    grid.replaceChildren();
    const {toView} = project([], bounds, VIEW_W, VIEW_H);
    const step = gridStep(Math.max(bounds.maxX - bounds.minX, bounds.maxZ - bounds.minZ));
    for (let x = Math.ceil(bounds.minX / step) * step; x <= bounds.maxX; x += step) {
      const a = toView(x, bounds.minZ);
      const b = toView(x, bounds.maxZ);
      grid.append(svg('line', {x1: a.u, y1: a.v, x2: b.u, y2: b.v, class: x === 0 ? 'axis' : ''}));
    }
    for (let z = Math.ceil(bounds.minZ / step) * step; z <= bounds.maxZ; z += step) {
      const a = toView(bounds.minX, z);
      const b = toView(bounds.maxX, z);
      grid.append(svg('line', {x1: a.u, y1: a.v, x2: b.u, y2: b.v, class: z === 0 ? 'axis' : ''}));
    }
    const label = svg('text', {x: 6, y: VIEW_H - 6, class: 'arm-scale'});
    label.textContent = `grid ${step} mm · x → · z ↑`;
    grid.append(label);
  }

  function drawSide() {
    const frame = ctx.frame;
    const result = chainOrigins(frame?.arm);
    if (result.error) {
      setAttr(side, 'data-state', 'none');
      setText(state,
              frame ? `no side view: ${result.error}` : 'no arm data yet (no telemetry frame)');
      setAttr(chain, 'points', '');
      joints.replaceChildren();
      setAttr(tip, 'cx', -100);
      return;
    }
    const {origins} = result;
    bounds = unionBounds(bounds, boundsOf(origins));
    drawGrid();
    const {points} = project(origins, bounds, VIEW_W, VIEW_H);
    setAttr(chain, 'points', polylinePoints(points));
    const outside = framesOutsideLimits(ctx.status?.joints_outside_limits);
    while (joints.children.length > points.length) joints.lastChild.remove();
    points.forEach((p, i) => {
      if (i >= joints.children.length) joints.append(svg('circle', {r: 4}));
      const dot = joints.children[i];
      setAttr(dot, 'cx', p.u.toFixed(1));
      setAttr(dot, 'cy', p.v.toFixed(1));
      setAttr(dot, 'data-frame', p.name);
      const bad = outside.has(p.name);
      setAttr(dot, 'class', bad ? 'outside' : '');
      setAttr(dot, 'r', bad ? '8' : '4');
    });
    const last = points[points.length - 1];
    setAttr(tip, 'cx', last.u.toFixed(1));
    setAttr(tip, 'cy', last.v.toFixed(1));
    const trusted = ctx.safety?.trusted === true;
    setAttr(side, 'data-state', trusted ? 'live' : 'old');
    const names = [...outside].map((n) => `J${['base', 'link1', 'link2', 'link3', 'link4'].indexOf(n) + 1}`);
    setText(state,
            (trusted ? `frame #${frame.sequence}` : `NOT CURRENT — frame #${frame.sequence}`) +
                (names.length ? ` · outside limits: ${names.join(', ')}` : ''));
    setAttr(picture, 'aria-label',
            `Side view of the arm, frame ${frame.sequence}${trusted ? '' : ', not current'}; tool tip at x ${
                Math.round(origins[origins.length - 1].x)} mm, z ${
                Math.round(origins[origins.length - 1].z)} mm`);
  }

  function drawTrust() {
    setAttr(root, 'data-trusted', String(ctx.safety?.trusted === true));
  }

  const offs = [
    ctx.on('status', drawTables),
    ctx.on('frame', drawSide),
    ctx.on('safety', drawTrust),
  ];
  drawTables();
  drawSide();
  drawTrust();
  return {
    dispose() {
      offs.forEach((off) => off());
      root.replaceChildren();
    },
    resized() {},
  };
}
