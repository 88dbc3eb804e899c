// trg viewer: terrain, Traversal Risk Graph, planned paths and sim replay from `trg serve`'s JSON API
// (docs/viewer.md). Map frame: x east, y north, z up, metres. The scene is z-up too: a map point
// (x, y, z) is drawn at (x - cx, y - cy, (z - z_min) * height_scale). Markers and paths are
// transparent materials so that they draw after (over) the terrain and graph.
import './style.css';
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { Line2 } from 'three/examples/jsm/lines/Line2.js';
import { LineMaterial } from 'three/examples/jsm/lines/LineMaterial.js';
import { LineGeometry } from 'three/examples/jsm/lines/LineGeometry.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const MAX_SIDE = Number(params.get('max_side') || 512);
const MAX_EDGES = Number(params.get('max_edges') || 300000);
// the access token of a server that needs one (off loopback, or --token): `trg serve` prints the
// page URL with ?token=...; every API request carries it as a Bearer token
const TOKEN = params.get('token') || '';
const authHeaders = () => (TOKEN ? { authorization: `Bearer ${TOKEN}` } : {});

const COLORS = {
  path: 0x22c55e,
  compare: { 1: 0xf97316, 3: 0x22c55e, 10: 0x3b82f6 },
  start: 0x22c55e,
  goal: 0xef4444,
  node: [0x0ea5e9, 0xd946ef, 0xfacc15], // valid, invalid, frontier (state 0, 1, 2)
  robot: 0xf472b6,
  trail: 0xf472b6,
  unknown: 0x9ca3af,
};
const COMPARE_GAMMAS = [1, 3, 10];

// ---------- state ----------
const S = {
  info: null,
  terrain: null,
  graph: null,
  sim: null,
  cx: 0, cy: 0, zBase: 0, zScale: 2, extent: 1,
  start: null, goal: null,
  planSeq: 0,
  mode: 'single', // 'single' | 'compare'
};

// test/automation hooks
const api = (window.__trg = {
  ready: false,
  plans: [],
  compare: [],
  renders: 0,
  error: null,
  timings: {}, // ms spent loading, per step
  worldToScreen,
  screenToWorld,
  setStartGoal: (start, goal) => { S.start = start; S.goal = goal; updateMarkers(); return planSingle(); },
  plan: (gamma) => planSingle(gamma),
  compareNow: () => planCompare(),
  requestRender: () => requestRender(),
  get state() { return { start: S.start, goal: S.goal, gamma: gammaValue(), mode: S.mode, view2d: $('view2d').checked }; },
  /** the edges drawn as lines now (0 while the graph is shown as tiles) */
  get drawnEdges() { return edgeLines ? edgeLines.geometry.getAttribute('position').count / 2 : 0; },
  /** the drawn edges with an end inside the box [x0, y0, x1, y1] (map metres) */
  drawnEdgesIn: (b) => {
    if (!edgeLines) return 0;
    const p = edgeLines.geometry.getAttribute('position');
    let n = 0;
    for (let i = 0; i < p.count; i += 2) {
      const inside = (k) => { const x = p.getX(k) + S.cx, y = p.getY(k) + S.cy; return x > b[0] && x < b[2] && y > b[1] && y < b[3]; };
      if (inside(i) || inside(i + 1)) n++;
    }
    return n;
  },
});

// ---------- three.js setup ----------
const container = $('view');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
renderer.setClearColor(0x0b1020);
container.appendChild(renderer.domElement);
renderer.domElement.id = 'view-canvas';

const scene = new THREE.Scene();
const world = new THREE.Group(); // scaled by the height exaggeration along z
scene.add(world);
const overlay = new THREE.Group(); // markers: positioned with toWorld(), not scaled
scene.add(overlay);

scene.add(new THREE.HemisphereLight(0xffffff, 0x303030, 0.7));
const sun = new THREE.DirectionalLight(0xffffff, 1.6);
sun.position.set(-1, 1, 1.2); // from the north-west, like a hillshade
scene.add(sun);

const persp = new THREE.PerspectiveCamera(45, 1, 0.05, 1e5);
persp.up.set(0, 0, 1);
const ortho = new THREE.OrthographicCamera(-1, 1, 1, -1, -1e5, 1e5);
ortho.up.set(0, 1, 0);
let camera = persp;

const orbit = new OrbitControls(persp, renderer.domElement);
orbit.enableDamping = false;
const pan2d = new OrbitControls(ortho, renderer.domElement);
pan2d.enableRotate = false;
pan2d.screenSpacePanning = true;
pan2d.mouseButtons = { LEFT: THREE.MOUSE.PAN, MIDDLE: THREE.MOUSE.DOLLY, RIGHT: THREE.MOUSE.PAN };
pan2d.enabled = false;
orbit.addEventListener('change', requestRender);
pan2d.addEventListener('change', requestRender);

const lineMaterials = new Set();
let needsRender = true;
function requestRender() { needsRender = true; }

function resize() {
  const w = Math.max(1, container.clientWidth), h = Math.max(1, container.clientHeight);
  renderer.setSize(w, h, false);
  persp.aspect = w / h;
  persp.updateProjectionMatrix();
  fitOrtho();
  for (const m of lineMaterials) m.resolution.set(w, h);
  requestRender();
}
function fitOrtho() {
  const w = Math.max(1, container.clientWidth), h = Math.max(1, container.clientHeight);
  const ex = S.info ? S.info.map.x_max - S.info.map.x_min : 1;
  const ey = S.info ? S.info.map.y_max - S.info.map.y_min : 1;
  const half = 0.53 * Math.max(ey, (ex * h) / w);
  ortho.left = (-half * w) / h; ortho.right = (half * w) / h; ortho.top = half; ortho.bottom = -half;
  ortho.updateProjectionMatrix();
}
window.addEventListener('resize', resize);

let lastFrame = performance.now();
function loop(now) {
  const dt = (now - lastFrame) / 1000;
  lastFrame = now;
  if (sim.playing) simAdvance(dt);
  if (trav.playing) travAdvance(dt);
  if (needsRender) {
    needsRender = false;
    const t = performance.now();
    renderer.render(scene, camera);
    api.renders++;
    api.timings.last_render = Math.round(performance.now() - t);
  }
  requestAnimationFrame(loop);
}

// ---------- coordinates ----------
function toWorld(x, y, z) { return new THREE.Vector3(x - S.cx, y - S.cy, (z - S.zBase) * S.zScale); }

/** terrain height at a map point (bilinear on the downsampled grid), z_min where unknown */
function heightAt(x, y) {
  const t = S.terrain;
  if (!t) return S.zBase;
  const fc = (x - t.x_min) / t.cell - 0.5, fr = (t.y_max - y) / t.cell - 0.5;
  const c0 = Math.max(0, Math.min(t.cols - 1, Math.floor(fc))), r0 = Math.max(0, Math.min(t.rows - 1, Math.floor(fr)));
  const c1 = Math.min(t.cols - 1, c0 + 1), r1 = Math.min(t.rows - 1, r0 + 1);
  const ac = Math.max(0, Math.min(1, fc - c0)), ar = Math.max(0, Math.min(1, fr - r0));
  let sum = 0, wsum = 0;
  for (const [r, c, w] of [[r0, c0, (1 - ar) * (1 - ac)], [r0, c1, (1 - ar) * ac], [r1, c0, ar * (1 - ac)], [r1, c1, ar * ac]]) {
    const v = t.heights[r * t.cols + c];
    if (v !== null && w > 0) { sum += v * w; wsum += w; }
  }
  return wsum > 0 ? sum / wsum : S.zBase;
}

/** page pixel of a map point in the current view */
function worldToScreen(x, y, z) {
  const v = toWorld(x, y, z ?? heightAt(x, y));
  v.project(camera);
  const r = renderer.domElement.getBoundingClientRect();
  return { x: r.left + ((v.x + 1) / 2) * r.width, y: r.top + ((1 - v.y) / 2) * r.height };
}

const raycaster = new THREE.Raycaster();
/** map point under a page pixel (on the terrain), or null */
function screenToWorld(px, py) {
  const r = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(((px - r.left) / r.width) * 2 - 1, -((py - r.top) / r.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const hits = raycaster.intersectObjects(terrainMeshes, false);
  if (hits.length === 0) return null;
  const p = hits[0].point;
  return { x: p.x + S.cx, y: p.y + S.cy };
}

// ---------- terrain ----------
const terrainMeshes = [];
const RAMP = [ // height colour ramp: dark blue-green lowlands to light sand tops (edges stay readable)
  [0.0, [0.13, 0.22, 0.30]],
  [0.3, [0.22, 0.38, 0.30]],
  [0.6, [0.50, 0.46, 0.30]],
  [0.85, [0.70, 0.62, 0.48]],
  [1.0, [0.86, 0.83, 0.76]],
];
function ramp(t) {
  t = Math.max(0, Math.min(1, t));
  for (let k = 1; k < RAMP.length; k++) {
    if (t <= RAMP[k][0]) {
      const [t0, a] = RAMP[k - 1], [t1, b] = RAMP[k];
      const u = (t - t0) / (t1 - t0);
      return [a[0] + (b[0] - a[0]) * u, a[1] + (b[1] - a[1]) * u, a[2] + (b[2] - a[2]) * u];
    }
  }
  return RAMP[RAMP.length - 1][1];
}

function buildTerrain(t) {
  const { rows, cols, heights } = t;
  const n = rows * cols;
  let lo = Infinity, hi = -Infinity;
  for (const v of heights) if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  if (!Number.isFinite(lo)) { lo = 0; hi = 1; }
  const span = Math.max(1e-6, hi - lo);
  const pos = new Float32Array(n * 3), col = new Float32Array(n * 3);
  for (let r = 0; r < rows; r++)
    for (let c = 0; c < cols; c++) {
      const i = r * cols + c, v = heights[i];
      pos[3 * i] = t.x_min + (c + 0.5) * t.cell - S.cx;
      pos[3 * i + 1] = t.y_max - (r + 0.5) * t.cell - S.cy;
      pos[3 * i + 2] = (v === null ? lo : v) - S.zBase;
      const rgb = v === null ? [0.6, 0.6, 0.6] : ramp((v - lo) / span);
      col.set(rgb, 3 * i);
    }
  const known = [], unknown = [];
  for (let r = 0; r + 1 < rows; r++)
    for (let c = 0; c + 1 < cols; c++) {
      const a = r * cols + c, b = a + 1, d = a + cols, e = d + 1;
      const ok = heights[a] !== null && heights[b] !== null && heights[d] !== null && heights[e] !== null;
      const list = ok ? known : unknown;
      // counter-clockwise seen from above (rows go south)
      list.push(a, d, b, b, d, e);
    }
  const posAttr = new THREE.BufferAttribute(pos, 3), colAttr = new THREE.BufferAttribute(col, 3);
  const gk = new THREE.BufferGeometry();
  gk.setAttribute('position', posAttr);
  gk.setAttribute('color', colAttr);
  gk.setIndex(new THREE.BufferAttribute(n > 65535 ? new Uint32Array(known) : new Uint16Array(known), 1));
  gk.computeVertexNormals();
  const meshK = new THREE.Mesh(gk, new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide }));
  world.add(meshK);
  terrainMeshes.push(meshK);
  if (unknown.length) {
    const gu = new THREE.BufferGeometry();
    gu.setAttribute('position', posAttr);
    gu.setIndex(new THREE.BufferAttribute(n > 65535 ? new Uint32Array(unknown) : new Uint16Array(unknown), 1));
    const meshU = new THREE.Mesh(gu, new THREE.MeshBasicMaterial({
      color: COLORS.unknown, transparent: true, opacity: 0.5, side: THREE.DoubleSide, depthWrite: false,
    }));
    world.add(meshU);
    terrainMeshes.push(meshU);
  }
}

// ---------- graph ----------
let edgeLines = null, nodePoints = null;
const LIFT = 0.03; // m above the terrain, so that lines are not hidden in it
function buildGraph(g) {
  const nodes = g.nodes, edges = g.edges;
  const ep = new Float32Array(edges.length * 6), ec = new Float32Array(edges.length * 6);
  for (let k = 0; k < edges.length; k++) {
    const [i, j, w] = edges[k];
    const a = nodes[i], b = nodes[j];
    if (!a || !b) continue;
    ep.set([a[0] - S.cx, a[1] - S.cy, a[2] - S.zBase + LIFT, b[0] - S.cx, b[1] - S.cy, b[2] - S.zBase + LIFT], 6 * k);
    const ww = Math.max(0, Math.min(1, Number(w) || 0));
    const rgb = [1, 1 - ww, 1 - ww]; // white (safe) to red (risky)
    ec.set(rgb, 6 * k);
    ec.set(rgb, 6 * k + 3);
  }
  const ge = new THREE.BufferGeometry();
  ge.setAttribute('position', new THREE.BufferAttribute(ep, 3));
  ge.setAttribute('color', new THREE.BufferAttribute(ec, 3));
  edgeLines = new THREE.LineSegments(ge, new THREE.LineBasicMaterial({ vertexColors: true, transparent: true, opacity: 0.7 }));
  edgeLines.renderOrder = 1;
  world.add(edgeLines);

  // valid nodes small, frontier and invalid ones larger so that they stand out
  nodePoints = new THREE.Group();
  const tmp = new THREE.Color();
  for (const [states, size] of [[[0], 2], [[1, 2], 4]]) {
    const sel = nodes.filter((nd) => states.includes(nd[3] ?? 0));
    if (sel.length === 0) continue;
    const np = new Float32Array(sel.length * 3), nc = new Float32Array(sel.length * 3);
    sel.forEach(([x, y, z, s], i) => {
      np.set([x - S.cx, y - S.cy, z - S.zBase + LIFT * 1.5], 3 * i);
      tmp.setHex(COLORS.node[s] ?? COLORS.node[0]);
      nc.set([tmp.r, tmp.g, tmp.b], 3 * i);
    });
    const gn = new THREE.BufferGeometry();
    gn.setAttribute('position', new THREE.BufferAttribute(np, 3));
    gn.setAttribute('color', new THREE.BufferAttribute(nc, 3));
    const pts = new THREE.Points(gn, new THREE.PointsMaterial({ vertexColors: true, size, sizeAttenuation: false }));
    pts.renderOrder = 2;
    nodePoints.add(pts);
  }
  world.add(nodePoints);
}

// ---------- level of detail for big graphs (tiles from the server, real edges when zoomed in) ----------
// A graph with more than TILE_EDGES live edges is not fetched whole: the server draws it as PNG
// tiles (/api/tiles/z/x/y.png, per pixel, white to red by w) that are draped over the terrain, a
// coarse level over the whole map and a finer one over the view; once the view holds fewer than
// about BOX_EDGES edges (estimated from the graph's density), those edges and their nodes are
// fetched (/api/graph?box=...) and drawn as lines and points. #lod says which.
const TILE_EDGES = Number(params.get('tile_edges') || 300000);
const BOX_EDGES = Number(params.get('box_edges') || 150000);
const TILE_PX = 256;
const lod = {
  mode: 'all', z: 0, base: null, detail: null, baseZ: 0, tilesLoaded: 0, detailTiles: 0, shown: 0, shownNodes: 0,
  busy: 0, pending: false, seq: 0, timer: null, key: '', boxAnswer: null,
};

function setLodLine(text) { $('lod').textContent = text; }
const num = (v) => Number(v).toLocaleString('en-US');

/** a drape over the known terrain whose texture is a canvas covering the tile square */
function makeDrape(canvasPx, renderOrder) {
  const T = S.info.tiles, src = terrainMeshes[0].geometry;
  const g = new THREE.BufferGeometry();
  const pos = src.getAttribute('position');
  g.setAttribute('position', pos);
  g.setIndex(src.getIndex());
  const uv = new Float32Array(pos.count * 2);
  for (let i = 0; i < pos.count; i++) {
    uv[2 * i] = (pos.getX(i) + S.cx - T.x_min) / T.side;
    uv[2 * i + 1] = (pos.getY(i) + S.cy - (T.y_max - T.side)) / T.side;
  }
  g.setAttribute('uv', new THREE.BufferAttribute(uv, 2));
  const canvas = document.createElement('canvas');
  canvas.width = canvasPx.w; canvas.height = canvasPx.h;
  const tex = new THREE.CanvasTexture(canvas);
  tex.colorSpace = THREE.SRGBColorSpace;
  tex.minFilter = THREE.LinearFilter;
  tex.generateMipmaps = false;
  tex.wrapS = tex.wrapT = THREE.ClampToEdgeWrapping;
  const mat = new THREE.MeshBasicMaterial({
    map: tex, transparent: true, depthWrite: false, polygonOffset: true, polygonOffsetFactor: -2, polygonOffsetUnits: -4,
  });
  const mesh = new THREE.Mesh(g, mat);
  mesh.renderOrder = renderOrder;
  world.add(mesh);
  return { mesh, canvas, ctx: canvas.getContext('2d'), tex };
}

/** one tile as an ImageBitmap; retried on 503 (the server draws a few at a time) */
async function fetchTile(z, x, y) {
  const url = `api/tiles/${z}/${x}/${y}.png?v=${S.info.graph.revision ?? 0}`;
  for (let attempt = 0; attempt < 8; attempt++) {
    const res = await fetch(url, { headers: authHeaders() });
    if (res.status === 503) { await new Promise((r) => setTimeout(r, 500 * (attempt + 1))); continue; }
    if (!res.ok) throw new Error(`tile ${z}/${x}/${y}: HTTP ${res.status}`);
    return createImageBitmap(await res.blob());
  }
  throw new Error(`tile ${z}/${x}/${y}: the server stayed busy`);
}
/** fetches tiles [z, x, y, px, py] three at a time and draws each on ctx at (px, py) */
async function drawTiles(list, ctx, tex, seq) {
  lod.busy++;
  try {
    let next = 0;
    const worker = async () => {
      while (next < list.length) {
        const [z, x, y, px, py] = list[next++];
        const img = await fetchTile(z, x, y);
        if (seq !== undefined && seq !== lod.seq) return; // the view moved on
        ctx.drawImage(img, px, py);
        tex.needsUpdate = true;
        lod.tilesLoaded++;
        requestRender();
      }
    };
    await Promise.all([worker(), worker(), worker()]);
  } finally {
    lod.busy--;
  }
}

async function setupTiles() {
  const T = S.info.tiles;
  lod.mode = 'tiles';
  lod.baseZ = Math.min(T.max_zoom, 2);
  const n = 1 << lod.baseZ;
  lod.base = makeDrape({ w: n * TILE_PX, h: n * TILE_PX }, 1);
  // the detail canvas: up to 4 x 4 tiles and a transparent pixel all round (clamped uv outside the window stays clear)
  lod.detail = makeDrape({ w: 4 * TILE_PX + 2, h: 4 * TILE_PX + 2 }, 2);
  lod.detail.mesh.visible = false;
  const list = [];
  for (let y = 0; y < n; y++) for (let x = 0; x < n; x++) list.push([lod.baseZ, x, y, x * TILE_PX, y * TILE_PX]);
  setLodLine(`graph of ${num(S.info.graph.edges)} edges: loading ${list.length} risk tiles…`);
  await drawTiles(list, lod.base.ctx, lod.base.tex);
  describeLod();
  orbit.addEventListener('change', scheduleLod);
  pan2d.addEventListener('change', scheduleLod);
}

/** the map box the camera sees (roughly, for the perspective view: around the orbit target) */
function viewBox() {
  let c, hw, hh;
  if (camera === ortho) {
    c = pan2d.target;
    hw = (ortho.right - ortho.left) / 2 / ortho.zoom; hh = (ortho.top - ortho.bottom) / 2 / ortho.zoom;
  } else {
    c = orbit.target;
    hh = persp.position.distanceTo(orbit.target) * Math.tan((persp.fov * Math.PI) / 360);
    hw = hh * persp.aspect;
  }
  const m = S.info.map;
  return [Math.max(m.x_min, c.x + S.cx - hw), Math.max(m.y_min, c.y + S.cy - hh), Math.min(m.x_max, c.x + S.cx + hw), Math.min(m.y_max, c.y + S.cy + hh)];
}

function scheduleLod() {
  clearTimeout(lod.timer);
  lod.pending = true;
  lod.timer = setTimeout(() => {
    lod.pending = false;
    updateLod().catch((e) => setLodLine(`level of detail: ${e.message}`));
  }, 250);
}

function disposeGraph() {
  for (const obj of [edgeLines, nodePoints]) {
    if (!obj) continue;
    world.remove(obj);
    obj.traverse((o) => { o.geometry?.dispose(); o.material?.dispose(); });
  }
  edgeLines = nodePoints = null;
}

async function updateLod() {
  if (lod.mode === 'all') return;
  const T = S.info.tiles, m = S.info.map;
  const [x0, y0, x1, y1] = viewBox();
  if (!(x1 > x0 && y1 > y0)) return;
  const share = ((x1 - x0) * (y1 - y0)) / ((m.x_max - m.x_min) * (m.y_max - m.y_min));
  const estimate = S.info.graph.edges * share;
  const seq = ++lod.seq;
  if (estimate <= BOX_EDGES) {
    // the edges themselves, in the view and a margin around it
    const mx = 0.15 * (x1 - x0), my = 0.15 * (y1 - y0);
    const box = [x0 - mx, y0 - my, x1 + mx, y1 + my].map((v) => v.toFixed(3));
    const key = `box ${box}`;
    if (key === lod.key) return;
    lod.busy++;
    try {
      const g = await getJson(`api/graph?box=${box.join(',')}&max_edges=${Math.min(1000000, 2 * BOX_EDGES)}`);
      if (seq !== lod.seq) return;
      disposeGraph();
      buildGraph(g);
      edgeLines.visible = $('show-edges').checked;
      nodePoints.visible = $('show-nodes').checked;
      lod.detail.mesh.visible = false;
      lod.base.mesh.visible = false; // the box covers the view and a margin: the real edges alone, not over a coarse carpet
      lod.mode = 'edges';
      lod.key = key;
      lod.shown = g.edges.length;
      lod.shownNodes = g.nodes.length;
      lod.boxAnswer = { box: g.box, edges_in_box: g.edges_in_box, truncated: g.truncated };
    } finally {
      lod.busy--;
    }
  } else {
    const w = Math.max(x1 - x0, y1 - y0);
    let z = Math.max(0, Math.min(T.max_zoom, Math.ceil(Math.log2((2 * T.side) / w))));
    const range = (zz) => {
      const ts = T.side / (1 << zz), n = 1 << zz;
      const c0 = Math.max(0, Math.floor((x0 - T.x_min) / ts)), c1 = Math.min(n - 1, Math.floor((x1 - T.x_min) / ts));
      const r0 = Math.max(0, Math.floor((T.y_max - y1) / ts)), r1 = Math.min(n - 1, Math.floor((T.y_max - y0) / ts));
      return { ts, c0, c1, r0, r1 };
    };
    let r = range(z);
    while (z > 0 && (r.c1 - r.c0 + 1 > 4 || r.r1 - r.r0 + 1 > 4)) r = range(--z);
    const key = `tiles ${z} ${r.c0} ${r.c1} ${r.r0} ${r.r1}`;
    if (key === lod.key) return;
    disposeGraph();
    lod.mode = 'tiles';
    lod.base.mesh.visible = $('show-edges').checked;
    lod.key = key;
    lod.z = z;
    lod.shown = lod.shownNodes = 0;
    if (z <= lod.baseZ) {
      lod.detail.mesh.visible = false;
      lod.detailTiles = 0;
    } else {
      const D = lod.detail, px = r.ts / TILE_PX;
      D.ctx.clearRect(0, 0, D.canvas.width, D.canvas.height);
      // the window: the tiles and one pixel all round, mapped from the square's uv
      const wx0 = T.x_min + r.c0 * r.ts - px, wy1 = T.y_max - r.r0 * r.ts + px;
      const ww = D.canvas.width * px, wh = D.canvas.height * px;
      const wy0 = wy1 - wh;
      D.tex.repeat.set(T.side / ww, T.side / wh);
      D.tex.offset.set(-(wx0 - T.x_min) / ww, (T.y_max - T.side - wy0) / wh);
      D.tex.needsUpdate = true;
      const list = [];
      for (let y = r.r0; y <= r.r1; y++) for (let x = r.c0; x <= r.c1; x++) list.push([z, x, y, 1 + (x - r.c0) * TILE_PX, 1 + (y - r.r0) * TILE_PX]);
      lod.detailTiles = list.length;
      D.mesh.visible = $('show-edges').checked;
      await drawTiles(list, D.ctx, D.tex, seq);
    }
  }
  if (seq === lod.seq) describeLod();
  requestRender();
}

function describeLod() {
  const g = S.info.graph;
  if (lod.mode === 'all') {
    const trunc = S.graph && S.graph.truncated ? ` (a subsample: every ${S.graph.edge_stride}th, ${num(S.graph.edges.length)} drawn)` : '';
    setLodLine(`graph: all ${num(g.edges)} edges and ${num(g.nodes)} nodes${trunc}`);
  } else if (lod.mode === 'edges') {
    const b = lod.boxAnswer;
    setLodLine(`graph of ${num(g.edges)} edges: the ${num(lod.shown)} edges and ${num(lod.shownNodes)} nodes in view ` +
      `(x ${fmt(b.box[0], 1)}..${fmt(b.box[2], 1)}, y ${fmt(b.box[1], 1)}..${fmt(b.box[3], 1)} m)${b.truncated ? `, capped from ${num(b.edges_in_box)}` : ''}; zoom out for the risk tiles`);
  } else {
    const T = S.info.tiles, z = Math.max(lod.z, lod.baseZ), cm = (100 * T.side) / (1 << z) / TILE_PX;
    setLodLine(`graph of ${num(g.edges)} edges: risk tiles, white safe to red risky (zoom ${z}, ${fmt(cm, 1)} cm per pixel` +
      `${lod.detailTiles ? `, ${lod.detailTiles} tiles in view` : ''}); zoom in to under ~${num(BOX_EDGES)} edges in view for the edges and nodes`);
  }
}

/** 2D top view centred on (x, y), `size` metres across the shorter side (tests and automation) */
function zoomTo(x, y, size) {
  if (camera !== ortho) { $('view2d').checked = true; setView2d(true); }
  pan2d.target.set(x - S.cx, y - S.cy, 0);
  ortho.position.set(x - S.cx, y - S.cy, 10 * S.extent + 10);
  ortho.zoom = Math.min(ortho.right - ortho.left, ortho.top - ortho.bottom) / size;
  ortho.updateProjectionMatrix();
  pan2d.update();
  if (lod.base) scheduleLod();
  requestRender();
}
api.lod = {
  get mode() { return lod.mode; }, get z() { return lod.z; }, get tiles() { return lod.tilesLoaded; },
  get detailTiles() { return lod.detailTiles; }, get shown() { return lod.shown; }, get busy() { return lod.busy > 0 || lod.pending; },
  get box() { return lod.boxAnswer; }, viewBox, zoomTo, update: () => updateLod(),
};

// ---------- paths and markers ----------
function makeLine(points, color, width, lift = 0.06) {
  const flat = [];
  for (const p of points) flat.push(p[0] - S.cx, p[1] - S.cy, (p.length > 2 ? p[2] : heightAt(p[0], p[1])) - S.zBase + lift);
  const geom = new LineGeometry();
  geom.setPositions(flat);
  const mat = new LineMaterial({ color, linewidth: width, worldUnits: false, depthTest: false, transparent: true });
  mat.resolution.set(container.clientWidth, container.clientHeight);
  lineMaterials.add(mat);
  const line = new Line2(geom, mat);
  line.computeLineDistances();
  line.renderOrder = 10;
  return line;
}
function disposeLine(line) {
  if (!line) return;
  line.parent?.remove(line);
  line.geometry.dispose();
  line.material.dispose();
  lineMaterials.delete(line.material);
}

const pathLines = [];
function clearPaths() {
  while (pathLines.length) disposeLine(pathLines.pop());
  requestRender();
}
function drawPath(plan, color, width) {
  const pts = plan.smoothed && plan.smoothed.length >= 2 ? plan.smoothed : plan.path;
  if (!pts || pts.length < 2) return;
  const line = makeLine(pts, color, width);
  world.add(line);
  pathLines.push(line);
  requestRender();
}

function markerMesh(color) {
  const g = new THREE.Group();
  const r = Math.max(0.15, S.extent * 0.012);
  const ball = new THREE.Mesh(new THREE.SphereGeometry(r, 20, 12), new THREE.MeshBasicMaterial({ color, depthTest: false, transparent: true }));
  const ring = new THREE.Mesh(new THREE.RingGeometry(r * 1.2, r * 1.6, 32),
    new THREE.MeshBasicMaterial({ color: 0xffffff, side: THREE.DoubleSide, depthTest: false, transparent: true }));
  ball.renderOrder = ring.renderOrder = 20;
  g.add(ring, ball);
  g.visible = false;
  overlay.add(g);
  return g;
}
let startMarker, goalMarker;
function placeMarker(m, p) {
  if (!p) { m.visible = false; return; }
  m.position.copy(toWorld(p[0], p[1], heightAt(p[0], p[1]))).add(new THREE.Vector3(0, 0, 0.1));
  m.visible = true;
}
function updateMarkers() {
  placeMarker(startMarker, S.start);
  placeMarker(goalMarker, S.goal);
  const f = (p) => (p ? `(${p[0].toFixed(2)}, ${p[1].toFixed(2)})` : '–');
  $('points').textContent = `start ${f(S.start)}, goal ${f(S.goal)}`;
  requestRender();
}

// ---------- status / metrics ----------
function setStatus(text, kind = '') {
  const el = $('status');
  el.textContent = text;
  el.className = 'status ' + kind;
}
const STATUS_TEXT = {
  goal_not_on_graph: 'goal off the graph', start_not_on_graph: 'start off the graph',
  goal_off_map: 'goal off the map', start_off_map: 'start off the map',
  goal_unknown: 'goal on unknown terrain', start_unknown: 'start on unknown terrain',
  goal_not_standable: 'goal not standable', start_not_standable: 'start not standable',
  no_path: 'start and goal are not connected', invalid_request: 'invalid request',
};
function describeFailure(plan) {
  const key = String(plan.status || '').trim().toLowerCase().replace(/[\s-]+/g, '_');
  const what = STATUS_TEXT[key] || String(plan.status || 'failed').replace(/_/g, ' ');
  return `no path: ${what}${plan.message ? ` (${plan.message})` : ''}`;
}
const fmt = (v, d) => (typeof v === 'number' && Number.isFinite(v) ? v.toFixed(d) : '–');
function hex(c) { return '#' + c.toString(16).padStart(6, '0'); }
function showMetrics(rows) {
  const body = rows.map(({ plan, color }) => {
    const m = plan.metrics || {}, ok = plan.status === 'found';
    return `<tr class="metric-row" data-gamma="${plan.safety}" data-status="${plan.status}">
      <td><span class="swatch" style="background:${hex(color)}"></span>Γ ${fmt(plan.safety, 1)}</td>
      <td class="m-length">${ok ? fmt(m.length_m, 2) : '–'}</td>
      <td class="m-risk">${ok ? fmt(m.normalised_risk, 4) : '–'}</td>
      <td class="m-time">${fmt(plan.time_ms, 2)}</td>
      <td>${ok ? (m.waypoints ?? (plan.path || []).length) : plan.status}</td></tr>`;
  });
  $('metrics').innerHTML = `<table><thead><tr><th>path</th><th title="path length">L<sub>path</sub> m</th>
    <th title="normalised risk W">W</th><th title="planning time">ms</th><th>wp</th></tr></thead><tbody>${body.join('')}</tbody></table>`;
}

// ---------- planning ----------
function gammaValue() { return Number($('gamma').value); }
function setGamma(v) { $('gamma').value = String(v); $('gamma-value').textContent = String(Number(v)); }

async function requestPlan(gamma) {
  let res, body;
  try {
    res = await fetch('api/plan', {
      method: 'POST', headers: { 'content-type': 'application/json', ...authHeaders() },
      body: JSON.stringify({ start: S.start, goal: S.goal, safety: gamma }),
    });
    body = await res.json().catch(() => ({}));
  } catch (e) {
    return { status: 'error', message: `server unreachable: ${e.message}`, safety: gamma, path: [], metrics: {} };
  }
  if (!res.ok) return { status: 'error', message: body.error || `HTTP ${res.status}`, safety: gamma, path: [], metrics: {}, http: res.status };
  if (body.safety === undefined) body.safety = gamma;
  return body;
}

async function planSingle(gamma = gammaValue()) {
  if (!S.start || !S.goal) { setStatus('click the terrain to set the start, then the goal'); return null; }
  const seq = ++S.planSeq;
  setStatus(`planning with Γ = ${gamma}…`);
  const plan = await requestPlan(gamma);
  if (seq !== S.planSeq) return plan; // superseded by a newer request
  S.mode = 'single';
  api.plans.push(plan);
  clearPaths();
  if (plan.status === 'found') {
    drawPath(plan, COLORS.path, 4);
    setStatus(`found: Γ = ${plan.safety}, ${fmt(plan.metrics.length_m, 2)} m, W = ${fmt(plan.metrics.normalised_risk, 4)}, ${fmt(plan.time_ms, 2)} ms`, 'ok');
  } else {
    setStatus(plan.status === 'error' ? `error: ${plan.message}` : describeFailure(plan), 'error');
  }
  showMetrics([{ plan, color: COLORS.path }]);
  return plan;
}

async function planCompare() {
  if (!S.start || !S.goal) { setStatus('compare: set a start and a goal first (click the terrain twice)'); return null; }
  const seq = ++S.planSeq;
  setStatus('comparing Γ = 1, 3, 10…');
  const plans = []; // one after the other, so that each time_ms is that plan's alone
  for (const g of COMPARE_GAMMAS) plans.push(await requestPlan(g));
  if (seq !== S.planSeq) return plans;
  S.mode = 'compare';
  api.plans.push(...plans);
  api.compare = plans;
  clearPaths();
  plans.forEach((p, k) => { if (p.status === 'found') drawPath(p, COLORS.compare[COMPARE_GAMMAS[k]], 4); });
  showMetrics(plans.map((plan, k) => ({ plan, color: COLORS.compare[COMPARE_GAMMAS[k]] })));
  const bad = plans.filter((p) => p.status !== 'found');
  if (bad.length === 0) setStatus('compare: orange Γ = 1 (optimistic), green Γ = 3 (balanced), blue Γ = 10 (conservative)', 'ok');
  else setStatus(bad.map((p) => `Γ = ${p.safety}: ${p.status === 'error' ? p.message : describeFailure(p)}`).join('; '), 'error');
  return plans;
}

function replan() { return S.mode === 'compare' ? planCompare() : planSingle(); }

// ---------- clicks ----------
let down = null;
renderer.domElement.addEventListener('pointerdown', (e) => { down = { x: e.clientX, y: e.clientY }; });
renderer.domElement.addEventListener('pointerup', (e) => {
  if (!down || e.button !== 0) return;
  const moved = Math.hypot(e.clientX - down.x, e.clientY - down.y);
  down = null;
  if (moved > 4 || !api.ready) return;
  const p = screenToWorld(e.clientX, e.clientY);
  if (!p) { setStatus('click on the terrain'); return; }
  const xy = [Number(p.x.toFixed(3)), Number(p.y.toFixed(3))];
  if (draw.on) { addDrawPoint(xy); return; }
  if (!S.start || S.goal) {
    S.start = xy; S.goal = null;
    S.planSeq++;
    clearPaths();
    updateMarkers();
    setStatus('start set: click the goal');
  } else {
    S.goal = xy;
    updateMarkers();
    replan();
  }
});

// ---------- the polygon tool: click points, double-click to close, POST api/zones ----------
const draw = { on: false, points: [], line: null };
function drawPreview() {
  disposeLine(draw.line);
  draw.line = null;
  if (draw.points.length >= 2) {
    const kind = $('zone-kind').value;
    draw.line = makeLine(densify([...draw.points, draw.points[0]]), ZONE_COLORS[kind] ?? 0xffffff, 2, 0.15);
    world.add(draw.line);
  }
  requestRender();
}
function addDrawPoint(xy) {
  const last = draw.points[draw.points.length - 1];
  if (last && last[0] === xy[0] && last[1] === xy[1]) return; // the clicks of a double-click
  draw.points.push(xy);
  setStatus(`zone: ${draw.points.length} point(s); double-click to close`);
  drawPreview();
}
function setDrawing(on) {
  draw.on = on;
  draw.points = [];
  drawPreview();
  $('zone-draw').textContent = on ? 'cancel drawing' : 'draw a zone';
  if (on) setStatus('zone: click its corners on the terrain, double-click to close');
}
async function closeZone() {
  if (!draw.on) return;
  const pts = draw.points.slice();
  if (pts.length < 3) { setStatus('a zone needs at least three points', 'error'); return; }
  const kind = $('zone-kind').value;
  const props = { kind };
  if (kind === 'avoid') props.factor = Number($('zone-factor').value);
  const body = { type: 'Feature', geometry: { type: 'Polygon', coordinates: [[...pts, pts[0]]] }, properties: props };
  setDrawing(false);
  try {
    const res = await fetch('api/zones?mode=add', { method: 'POST', headers: { ...authHeaders(), 'content-type': 'application/json' }, body: JSON.stringify(body) });
    const j = await res.json().catch(() => ({}));
    if (!res.ok) { setStatus(`zone refused: ${j.error ?? res.status}`, 'error'); return; }
    const c = j.changed || {};
    setStatus(`zone added: ${c.nodes_invalidated ?? 0} nodes and ${c.edges_removed ?? 0} edges taken (${c.nodes_rechecked ?? 0} nodes re-checked)`);
  } catch (e) { setStatus(`zone: ${e.message}`, 'error'); return; }
  await afterZoneChange();
}
async function clearZones() {
  try { await fetch('api/zones', { method: 'DELETE', headers: authHeaders() }); } catch (e) { setStatus(`zones: ${e.message}`, 'error'); }
  await afterZoneChange();
}
renderer.domElement.addEventListener('dblclick', () => { closeZone(); });
$('zone-draw').addEventListener('click', () => setDrawing(!draw.on));
$('zone-kind').addEventListener('change', () => drawPreview());
$('zones-clear').addEventListener('click', () => clearZones());
api.draw = { get points() { return draw.points.slice(); }, get on() { return draw.on; } };

// ---------- controls ----------
let sliderTimer = null;
$('gamma').addEventListener('input', () => {
  $('gamma-value').textContent = $('gamma').value;
  clearTimeout(sliderTimer);
  sliderTimer = setTimeout(() => planSingle(), 120);
});
$('gamma').addEventListener('change', () => { clearTimeout(sliderTimer); $('gamma-value').textContent = $('gamma').value; planSingle(); });
for (const g of [1, 3, 10]) $(`btn-g${g}`).addEventListener('click', () => { setGamma(g); planSingle(g); });
$('btn-compare').addEventListener('click', () => planCompare());
$('btn-clear').addEventListener('click', () => {
  S.start = S.goal = null; S.planSeq++; S.mode = 'single'; clearPaths(); updateMarkers();
  $('metrics').innerHTML = '<div class="small">no plan yet</div>';
  setStatus('cleared: click the terrain to set the start');
});
$('show-edges').addEventListener('change', (e) => {
  if (edgeLines) edgeLines.visible = e.target.checked;
  if (lod.base) lod.base.mesh.visible = e.target.checked && lod.mode !== 'edges';
  if (lod.detail) lod.detail.mesh.visible = e.target.checked && lod.mode === 'tiles' && lod.detailTiles > 0;
  requestRender();
});
$('show-nodes').addEventListener('change', (e) => { if (nodePoints) nodePoints.visible = e.target.checked; requestRender(); });
$('zscale').addEventListener('change', (e) => { setZScale(Number(e.target.value)); });
$('view2d').addEventListener('change', (e) => setView2d(e.target.checked));

function setZScale(s) {
  S.zScale = s;
  world.scale.set(1, 1, s);
  updateMarkers();
  sim.ready && simShow(sim.index);
  if (trav.ready) { const t = trav.time; travShow(trav.index); trav.time = t; }
  requestRender();
}
function setView2d(on) {
  camera = on ? ortho : persp;
  orbit.enabled = !on;
  pan2d.enabled = on;
  if (lod.base) scheduleLod();
  requestRender();
}
function resetCameras() {
  const e = S.extent;
  persp.position.set(0, -1.15 * e, 0.95 * e);
  orbit.target.set(0, 0, 0);
  orbit.update();
  ortho.position.set(0, 0, 10 * e + 10);
  ortho.zoom = 1;
  pan2d.target.set(0, 0, 0);
  ortho.lookAt(0, 0, 0);
  pan2d.update();
  fitOrtho();
}

// ---------- sim replay ----------
const sim = { ready: false, playing: false, time: 0, index: 0, traj: [], events: [], robot: null, trail: null, lastPath: null };

function buildSim(data) {
  const traj = data.trajectory || [];
  if (traj.length === 0) return;
  sim.traj = traj;
  sim.events = (data.run && data.run.events) || [];
  sim.ready = true;
  const run = data.run || {};
  $('sim').hidden = false;
  const reasons = run.replans_by_reason ? Object.entries(run.replans_by_reason).map(([k, v]) => `${k} ${v}`).join(', ') : '';
  $('sim-info').textContent = `${run.outcome ?? '?'} at t = ${fmt(run.duration_s, 1)} s, ${fmt(run.distance_m, 1)} m driven, ` +
    `${run.replans ?? sim.events.filter((e) => e.kind === 'replan').length} replans${reasons ? ` (${reasons})` : ''}, prior ${run.run?.prior ?? '?'}`;
  $('sim-time').max = String(traj.length - 1);

  // robot: a cone pointing along the heading
  const r = Math.max(0.25, S.extent * 0.012);
  const robot = new THREE.Group();
  const body = new THREE.Mesh(new THREE.ConeGeometry(r * 0.7, r * 2.2, 16), new THREE.MeshBasicMaterial({ color: COLORS.robot, depthTest: false, transparent: true }));
  body.rotation.z = -Math.PI / 2; // cone axis (+y) to +x
  body.renderOrder = 21;
  robot.add(body);
  overlay.add(robot);
  sim.robot = robot;

  // replan / sub-goal / end event markers on the ground
  const order = { subgoal: 0, replan: 1 }; // replans drawn on top of the sub-goals chosen with them
  const ev = sim.events.filter((e) => Array.isArray(e.where)).sort((a, b) => (order[a.kind] ?? 2) - (order[b.kind] ?? 2));
  const kinds = { replan: 0xfb923c, subgoal: 0x22d3ee };
  const pos = new Float32Array(ev.length * 3), col = new Float32Array(ev.length * 3), c = new THREE.Color();
  ev.forEach((e, k) => {
    pos.set([e.where[0] - S.cx, e.where[1] - S.cy, heightAt(e.where[0], e.where[1]) - S.zBase + 0.08], 3 * k);
    c.setHex(kinds[e.kind] ?? 0x4ade80);
    col.set([c.r, c.g, c.b], 3 * k);
  });
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  g.setAttribute('color', new THREE.BufferAttribute(col, 3));
  sim.eventPoints = new THREE.Points(g, new THREE.PointsMaterial({ vertexColors: true, size: 6, sizeAttenuation: false, depthTest: false }));
  sim.eventPoints.renderOrder = 15;
  world.add(sim.eventPoints);

  // walls added to the true terrain
  for (const w of run.run?.walls || []) {
    const line = makeLine([[...w.from, heightAt(...w.from) + w.height], [...w.to, heightAt(...w.to) + w.height]], 0xfde047, 5, 0);
    world.add(line);
  }
  if (Array.isArray(run.last_path) && run.last_path.length >= 2) {
    sim.lastPath = makeLine(run.last_path, 0xa78bfa, 2);
    sim.lastPath.visible = false;
    world.add(sim.lastPath);
  }
  drawSimTrack();
  simShow(0);
}

function simIndexAt(t) {
  const tr = sim.traj;
  let lo = 0, hi = tr.length - 1;
  while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (tr[mid].t <= t) lo = mid; else hi = mid - 1; }
  return lo;
}
function simShow(i) {
  const tr = sim.traj;
  i = Math.max(0, Math.min(tr.length - 1, i));
  sim.index = i;
  const s = tr[i];
  $('sim-time').value = String(i);
  sim.robot.position.copy(toWorld(s.x, s.y, s.z ?? heightAt(s.x, s.y))).add(new THREE.Vector3(0, 0, 0.15));
  sim.robot.rotation.z = s.heading || 0;
  disposeLine(sim.trail);
  sim.trail = null;
  if (i >= 1) {
    const pts = tr.slice(0, i + 1).map((p) => [p.x, p.y, p.z ?? heightAt(p.x, p.y)]);
    sim.trail = makeLine(pts, COLORS.trail, 3, 0.05);
    world.add(sim.trail);
  }
  if (sim.lastPath) sim.lastPath.visible = i === tr.length - 1;
  $('sim-clock').textContent = `t = ${fmt(s.t, 1)} / ${fmt(tr[tr.length - 1].t, 1)} s`;
  $('sim-state').textContent = `t ${fmt(s.t, 1)} s  nodes ${s.nodes ?? '–'}  edges ${s.edges ?? '–'}  frontier ${s.frontier ?? '–'}`;
  const past = sim.events.filter((e) => e.t <= s.t + 1e-9);
  const replans = past.filter((e) => e.kind === 'replan').length;
  const last = past[past.length - 1];
  $('sim-event').textContent = `${replans} replans so far` + (last ? `; last event at t = ${fmt(last.t, 1)} s: ${last.kind}, ${last.detail}` : '');
  drawSimChart();
  requestRender();
}
function simAdvance(dt) {
  const tr = sim.traj, tEnd = tr[tr.length - 1].t;
  sim.time = Math.min(tEnd, sim.time + dt * Number($('sim-speed').value));
  const i = simIndexAt(sim.time);
  if (i !== sim.index) simShow(i);
  if (sim.time >= tEnd) simPlay(false);
}
function simPlay(on) {
  sim.playing = on;
  $('sim-play').textContent = on ? 'pause' : 'play';
  if (on && sim.index >= sim.traj.length - 1) { sim.time = 0; simShow(0); }
}
function drawSimTrack() {
  const cv = $('sim-events');
  cv.width = cv.clientWidth || 276;
  const ctx = cv.getContext('2d'), tEnd = sim.traj[sim.traj.length - 1].t || 1;
  ctx.clearRect(0, 0, cv.width, cv.height);
  const inset = 8; // the range thumb's half width
  for (const e of sim.events) {
    const x = inset + (e.t / tEnd) * (cv.width - 2 * inset);
    ctx.fillStyle = e.kind === 'replan' ? '#fb923c' : e.kind === 'subgoal' ? '#22d3ee' : '#4ade80';
    ctx.fillRect(Math.round(x), e.kind === 'replan' ? 0 : 7, 1, 7);
  }
}
function drawSimChart() {
  const cv = $('sim-chart');
  if (cv.width !== (cv.clientWidth || 276)) cv.width = cv.clientWidth || 276;
  const ctx = cv.getContext('2d'), tr = sim.traj, W = cv.width, Hh = cv.height;
  ctx.clearRect(0, 0, W, Hh);
  const tEnd = tr[tr.length - 1].t || 1;
  const series = [['nodes', '#38bdf8'], ['frontier', '#facc15']];
  for (const [key, color] of series) {
    const max = Math.max(1, ...tr.map((p) => p[key] || 0));
    ctx.strokeStyle = color;
    ctx.beginPath();
    tr.forEach((p, k) => {
      const x = (p.t / tEnd) * W, y = Hh - 2 - ((p[key] || 0) / max) * (Hh - 6);
      k ? ctx.lineTo(x, y) : ctx.moveTo(x, y);
    });
    ctx.stroke();
  }
  ctx.fillStyle = '#9ca3af';
  ctx.font = '10px sans-serif';
  ctx.fillText('nodes', 2, 10);
  ctx.fillStyle = '#facc15';
  ctx.fillText('frontier', 36, 10);
  const x = (tr[sim.index].t / tEnd) * W;
  ctx.strokeStyle = '#f472b6';
  ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, Hh); ctx.stroke();
}
$('sim-time').addEventListener('input', (e) => { simPlay(false); const i = Number(e.target.value); sim.time = sim.traj[i].t; simShow(i); });
$('sim-play').addEventListener('click', () => simPlay(!sim.playing));

// ---------- traverse replay (trg serve --traverse DIR: a physics run of trg traverse) ----------
// trunk box and feet/wheels at each sample of trajectory.csv, over the terrain; the planned path
// (white), the whole travelled track (faint orange) and the part travelled so far (orange)
const trav = {
  ready: false, playing: false, time: 0, index: 0, c: {}, samples: [], feet: [], run: {},
  trunk: null, feetMeshes: [], done: null, all: null, planned: null,
};
const TRAV_COLORS = { planned: 0xffffff, track: 0xf97316, trunk: 0xf472b6, contact: 0x4ade80, air: 0x64748b };
const DEG = Math.PI / 180;

/** the trunk box [length, width, height] from where the feet are around the trunk (robot-agnostic) */
function trunkSize(data) {
  const { c, samples, feet } = trav;
  const s = samples.find((r) => r[c.t] >= 0) || samples[0];
  if (!feet.length) return [0.5, 0.3, 0.15];
  const yaw = s[c.yaw_deg] * DEG, cy = Math.cos(yaw), sy = Math.sin(yaw);
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const f of feet) {
    const dx = s[c[`${f}_x`]] - s[c.x], dy = s[c[`${f}_y`]] - s[c.y];
    const bx = cy * dx + sy * dy, by = -sy * dx + cy * dy;
    x0 = Math.min(x0, bx); x1 = Math.max(x1, bx); y0 = Math.min(y0, by); y1 = Math.max(y1, by);
  }
  const L = Math.max(0.15, x1 - x0), W = Math.max(0.1, 0.75 * (y1 - y0));
  return [L, W, Math.max(0.06, 0.35 * W)];
}

function buildTraverse(data) {
  if (!Array.isArray(data.samples) || data.samples.length === 0) return;
  trav.c = Object.fromEntries(data.columns.map((name, i) => [name, i]));
  trav.samples = data.samples;
  trav.feet = data.feet || [];
  trav.run = data.run || {};
  const run = trav.run, c = trav.c;
  $('trav').hidden = false;
  const reached = run.outcome === 'reached';
  const info = $('trav-info');
  info.textContent = `${run.robot?.name ?? 'robot'}: ${run.outcome}${run.detail ? ` (${run.detail})` : ''} at t = ${fmt(run.time_s, 1)} s; ` +
    `L_trav ${fmt(run.L_trav_m, 2)} of L_path ${fmt(run.L_path_m, 2)} m, T = ${fmt(run.T, 3)}, slip ${fmt(run.slip_m, 2)} m, ` +
    `peak roll ${fmt(run.peak_roll_deg, 1)}° pitch ${fmt(run.peak_pitch_deg, 1)}°, friction ${fmt(run.friction, 2)}`;
  info.className = 'small ' + (reached ? 'ok' : 'error');
  info.dataset.outcome = run.outcome;
  $('trav-time').max = String(trav.samples.length - 1);
  $('trav-note').textContent = `${data.dir}: ${data.samples_sent ?? trav.samples.length} of ${data.rows_total} samples` +
    (data.stride > 1 ? ` (every ${data.stride}th, and the last)` : '') + `, ${trav.feet.length} feet/wheels`;

  trav.planned = makeLine(data.path, TRAV_COLORS.planned, 3, 0.05);
  trav.plannedPoints = data.path.length;
  world.add(trav.planned);
  const track = trav.samples.map((s) => [s[c.x], s[c.y], s[c.z]]);
  if (track.length >= 2) {
    trav.all = makeLine(track, TRAV_COLORS.track, 1.5, 0);
    trav.all.material.opacity = 0.45;
    world.add(trav.all);
  }
  const [L, W, H] = trunkSize(data);
  trav.trunk = new THREE.Mesh(new THREE.BoxGeometry(L, W, H),
    new THREE.MeshLambertMaterial({ color: TRAV_COLORS.trunk, emissive: 0x401028 }));
  trav.trunk.renderOrder = 22;
  overlay.add(trav.trunk);
  const r = Math.max(0.03, 0.12 * W);
  for (let k = 0; k < trav.feet.length; k++) {
    const m = new THREE.Mesh(new THREE.SphereGeometry(r, 12, 8),
      new THREE.MeshBasicMaterial({ color: TRAV_COLORS.air, depthTest: false, transparent: true }));
    m.renderOrder = 23;
    overlay.add(m);
    trav.feetMeshes.push(m);
  }
  trav.path = data.path;
  trav.ready = true;
  travShow(0);
  travFrame();
}

function travIndexAt(t) {
  const tr = trav.samples, ti = trav.c.t;
  let lo = 0, hi = tr.length - 1;
  while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (tr[mid][ti] <= t) lo = mid; else hi = mid - 1; }
  return lo;
}
function travShow(i) {
  const tr = trav.samples, c = trav.c;
  i = Math.max(0, Math.min(tr.length - 1, i));
  trav.index = i;
  const s = tr[i];
  trav.time = s[c.t];
  $('trav-time').value = String(i);
  trav.trunk.position.copy(toWorld(s[c.x], s[c.y], s[c.z]));
  trav.trunk.rotation.set(s[c.roll_deg] * DEG, s[c.pitch_deg] * DEG, s[c.yaw_deg] * DEG, 'ZYX');
  let touching = 0;
  trav.feet.forEach((f, k) => {
    const m = trav.feetMeshes[k], on = s[c[`${f}_contact`]] === 1;
    m.position.copy(toWorld(s[c[`${f}_x`]], s[c[`${f}_y`]], s[c[`${f}_z`]]));
    m.material.color.setHex(on ? TRAV_COLORS.contact : TRAV_COLORS.air);
    touching += on ? 1 : 0;
  });
  disposeLine(trav.done);
  trav.done = null;
  if (i >= 1) {
    trav.done = makeLine(tr.slice(0, i + 1).map((p) => [p[c.x], p[c.y], p[c.z]]), TRAV_COLORS.track, 3.5, 0);
    world.add(trav.done);
  }
  const tEnd = tr[tr.length - 1][c.t];
  $('trav-clock').textContent = `t = ${fmt(s[c.t], 2)} / ${fmt(tEnd, 2)} s`;
  const v = (name, d) => (c[name] === undefined ? '–' : fmt(s[c[name]], d));
  $('trav-state').textContent = `${s[c.t] < 0 ? 'settling ' : ''}x ${v('x', 2)} y ${v('y', 2)} z ${v('z', 2)} m  ` +
    `roll ${v('roll_deg', 1)}° pitch ${v('pitch_deg', 1)}° yaw ${v('yaw_deg', 0)}°  speed ${v('speed', 2)} m/s  ` +
    `s ${v('s', 2)} m  cross-track ${v('cross_track', 2)} m  feet in contact ${touching}/${trav.feet.length}`;
  requestRender();
}
function travAdvance(dt) {
  const tr = trav.samples, ti = trav.c.t, tEnd = tr[tr.length - 1][ti];
  trav.time = Math.min(tEnd, trav.time + dt * Number($('trav-speed').value));
  const i = travIndexAt(trav.time);
  if (i !== trav.index) { const t = trav.time; travShow(i); trav.time = t; }
  if (trav.time >= tEnd) travPlay(false);
}
function travPlay(on) {
  trav.playing = on;
  $('trav-play').textContent = on ? 'pause' : 'play';
  if (on && trav.index >= trav.samples.length - 1) travShow(0);
}
/** both cameras on the run: the box of the planned path and the track, with a margin */
function travFrame() {
  const c = trav.c;
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  const grow = (x, y) => { x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y); };
  for (const p of trav.path) grow(p[0], p[1]);
  for (const s of trav.samples) grow(s[c.x], s[c.y]);
  const size = Math.max(x1 - x0, y1 - y0) + 2, mx = (x0 + x1) / 2, my = (y0 + y1) / 2;
  const target = toWorld(mx, my, heightAt(mx, my));
  orbit.target.copy(target);
  persp.position.set(target.x, target.y - 1.1 * size, target.z + 0.9 * size);
  orbit.update();
  pan2d.target.set(target.x, target.y, 0);
  ortho.position.set(target.x, target.y, 10 * S.extent + 10);
  ortho.zoom = Math.max(1, (ortho.top - ortho.bottom) / (1.1 * size));
  ortho.updateProjectionMatrix();
  pan2d.update();
  requestRender();
}
$('trav-frame').addEventListener('click', travFrame);
$('trav-time').addEventListener('input', (e) => { travPlay(false); travShow(Number(e.target.value)); });
$('trav-play').addEventListener('click', () => travPlay(!trav.playing));
api.traverse = {
  get ready() { return trav.ready; },
  get index() { return trav.index; },
  get playing() { return trav.playing; },
  get count() { return trav.samples.length; },
  show: (i) => { travPlay(false); travShow(i); },
  /** the sample at i as {column: value} */
  sample: (i) => Object.fromEntries(Object.entries(trav.c).map(([k, j]) => [k, trav.samples[i][j]])),
  /** the drawn trunk and feet, in map coordinates (z unscaled) */
  drawn: () => ({
    trunk: { x: trav.trunk.position.x + S.cx, y: trav.trunk.position.y + S.cy, z: trav.trunk.position.z / S.zScale + S.zBase },
    yaw: trav.trunk.rotation.z, planned_points: trav.plannedPoints, track_points: trav.done ? trav.index + 1 : 0,
    track_all: Boolean(trav.all), feet: trav.feetMeshes.map((m) => ({ x: m.position.x + S.cx, y: m.position.y + S.cy, contact: m.material.color.getHex() === TRAV_COLORS.contact })),
  }),
};

// ---------- loading ----------
async function getJson(url) {
  const res = await fetch(url, { headers: authHeaders() });
  const body = await res.json().catch(() => ({}));
  if (!res.ok) { const e = new Error(body.error || `HTTP ${res.status}`); e.status = res.status; throw e; }
  return body;
}

function timed(name, f) {
  const t = performance.now(), done = (v) => { api.timings[name] = Math.round(performance.now() - t); return v; };
  const r = f();
  return r instanceof Promise ? r.then(done) : done(r);
}

// ---------- zones (issue 16): GET api/zones drawn over the terrain ----------
const ZONE_COLORS = { keep_out: 0xef4444, allowed: 0x22c55e, avoid: 0xf97316 };
const zoneLines = [];
const zoneHatch = []; // the keep-out zones' hatching (not counted in zones.lines: one line per ring there)
/** the rings of a Polygon / MultiPolygon / GeometryCollection geometry */
function zoneRings(g) {
  if (!g) return [];
  if (g.type === 'Polygon') return g.coordinates || [];
  if (g.type === 'MultiPolygon') return (g.coordinates || []).flat();
  if (g.type === 'GeometryCollection') return (g.geometries || []).flatMap(zoneRings);
  return [];
}
/** a ring with points every terrain cell or so (at most 2000), so that its line follows the ground */
function densify(ring) {
  let perim = 0;
  for (let k = 1; k < ring.length; ++k) perim += Math.hypot(ring[k][0] - ring[k - 1][0], ring[k][1] - ring[k - 1][1]);
  const step = Math.max(S.terrain ? S.terrain.cell : 1, perim / 2000);
  const out = [];
  for (let k = 1; k < ring.length; ++k) {
    const [x0, y0] = ring[k - 1], [x1, y1] = ring[k];
    const n = Math.max(1, Math.ceil(Math.hypot(x1 - x0, y1 - y0) / step));
    for (let i = 0; i < n; ++i) out.push([x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n]);
  }
  if (ring.length) out.push([ring[ring.length - 1][0], ring[ring.length - 1][1]]);
  return out;
}
/** diagonal hatch segments [[x0, y0], [x1, y1]] inside the rings (even-odd rule), at most ~40 lines:
 *  keep-out zones are drawn hatched, so that their inside reads as forbidden ground */
function hatch(rings) {
  let lo = Infinity, hi = -Infinity, span = 0;
  for (const r of rings) for (const [x, y] of r) { lo = Math.min(lo, x - y); hi = Math.max(hi, x - y); }
  span = hi - lo;
  if (!(span > 0)) return [];
  const step = Math.max(span / 40, S.terrain ? 3 * S.terrain.cell : 0);
  const out = [];
  for (let c = lo + step / 2; c < hi; c += step) {
    const us = []; // where the line x - y = c crosses the rings, as u = x + y
    for (const r of rings) {
      for (let k = 1; k < r.length; ++k) {
        const [x0, y0] = r[k - 1], [x1, y1] = r[k];
        const c0 = x0 - y0, c1 = x1 - y1;
        if ((c0 <= c && c < c1) || (c1 <= c && c < c0)) {
          const t = (c - c0) / (c1 - c0);
          us.push(x0 + y0 + t * (x1 + y1 - x0 - y0));
        }
      }
    }
    us.sort((a, b) => a - b);
    for (let i = 0; i + 1 < us.length; i += 2) out.push([[(us[i] + c) / 2, (us[i] - c) / 2], [(us[i + 1] + c) / 2, (us[i + 1] - c) / 2]]);
  }
  return out;
}
function drawZones(fc) {
  while (zoneLines.length) disposeLine(zoneLines.pop());
  while (zoneHatch.length) disposeLine(zoneHatch.pop());
  const counts = { keep_out: 0, allowed: 0, avoid: 0 };
  let hidden = 0;
  for (const f of (fc && fc.features) || []) {
    const kind = f.properties && f.properties.kind;
    if (!(kind in counts)) continue;
    counts[kind] += 1;
    const rings = zoneRings(f.geometry);
    if (!rings.length) hidden += 1;
    for (const ring of rings) {
      if (!Array.isArray(ring) || ring.length < 2) continue;
      const line = makeLine(densify(ring), ZONE_COLORS[kind], kind === 'keep_out' ? 4 : 3, 0.12);
      line.userData.zone = kind;
      world.add(line);
      zoneLines.push(line);
    }
    if (kind === 'keep_out') {
      const polys = f.geometry && f.geometry.type === 'MultiPolygon' ? f.geometry.coordinates || [] : [rings];
      for (const poly of polys) {
        for (const seg of hatch((poly || []).filter((r) => Array.isArray(r) && r.length >= 2))) {
          const h = makeLine(densify(seg), ZONE_COLORS.keep_out, 1.5, 0.1);
          h.userData.zone = 'keep_out_hatch';
          world.add(h);
          zoneHatch.push(h);
        }
      }
    }
  }
  const parts = Object.entries(counts).filter(([, n]) => n > 0).map(([k, n]) => `${n} ${k}`);
  $('zones-info').textContent = parts.length ? parts.join(', ') + (hidden ? ` (${hidden} not drawable: no polygon in map metres)` : '') : 'none';
  api.zones = { features: (fc && fc.features) || [], lines: zoneLines.length, hatch: zoneHatch.length, counts };
  requestRender();
}
async function refreshZones() {
  try { drawZones(await getJson('api/zones')); } catch (e) { console.warn('zones:', e.message); }
}
api.refreshZones = () => refreshZones();

// ---------- the graph drawn again after a change made from the page (a zone added or cleared) ----------
// The server's graph has a new revision: a small graph is fetched and drawn again whole; a big
// one redraws its coarse tiles (their URLs carry the revision) and the view's level of detail.
async function refreshGraph() {
  const info = await getJson('api/info');
  S.info.graph = info.graph;
  if (lod.mode === 'all') {
    S.graph = await getJson(`api/graph?max_edges=${MAX_EDGES}`);
    disposeGraph();
    buildGraph(S.graph);
    edgeLines.visible = $('show-edges').checked;
    nodePoints.visible = $('show-nodes').checked;
  } else {
    const n = 1 << lod.baseZ, list = [];
    for (let y = 0; y < n; y++) for (let x = 0; x < n; x++) list.push([lod.baseZ, x, y, x * TILE_PX, y * TILE_PX]);
    lod.base.ctx.clearRect(0, 0, lod.base.canvas.width, lod.base.canvas.height);
    await drawTiles(list, lod.base.ctx, lod.base.tex);
    lod.key = ''; // the view's tiles or box again, at the new revision
    await updateLod();
  }
  api.graphRevision = info.graph.revision ?? 0;
  describeLod();
  requestRender();
}
api.refreshGraph = () => refreshGraph();
/** after a zone change: the zones, the graph they changed, and the plan on it */
async function afterZoneChange() {
  await refreshZones();
  try { await refreshGraph(); } catch (e) { setStatus(`graph: ${e.message}`, 'error'); }
  if (S.start && S.goal) replan();
}
$('zones-reload').addEventListener('click', () => refreshZones());

async function main() {
  resize();
  requestAnimationFrame(loop);
  try {
    setStatus('loading map info…');
    S.info = await getJson('api/info');
    const m = S.info.map;
    S.cx = (m.x_min + m.x_max) / 2; S.cy = (m.y_min + m.y_max) / 2; S.zBase = m.z_min ?? 0;
    S.extent = Math.max(m.x_max - m.x_min, m.y_max - m.y_min);
    const gi = S.info.graph || {};
    api.graphRevision = gi.revision ?? 0;
    $('map-info').textContent = `${m.file}: ${m.cols} × ${m.rows} cells at ${m.resolution} m, ` +
      `x [${fmt(m.x_min, 1)}, ${fmt(m.x_max, 1)}] y [${fmt(m.y_min, 1)}, ${fmt(m.y_max, 1)}], z [${fmt(m.z_min, 2)}, ${fmt(m.z_max, 2)}] m, ` +
      `${fmt(100 * (m.known_fraction ?? 1), 1)} % known; graph ${gi.nodes ?? '?'} nodes, ${gi.edges ?? '?'} edges (${gi.source ?? '?'})`;
    if (S.info.params && typeof S.info.params.safety_factor === 'number') setGamma(S.info.params.safety_factor);
    startMarker = markerMesh(COLORS.start);
    goalMarker = markerMesh(COLORS.goal);
    resetCameras();
    setZScale(Number($('zscale').value));

    setStatus('loading terrain…');
    S.terrain = await timed('terrain_fetch', () => getJson(`api/terrain?max_side=${MAX_SIDE}`));
    timed('terrain_build', () => buildTerrain(S.terrain));
    requestRender();

    if ((gi.edges ?? 0) > TILE_EDGES && S.info.tiles && terrainMeshes.length) {
      setStatus('loading graph tiles…');
      await timed('tiles', () => setupTiles());
    } else {
      setStatus('loading graph…');
      S.graph = await timed('graph_fetch', () => getJson(`api/graph?max_edges=${MAX_EDGES}`));
      timed('graph_build', () => buildGraph(S.graph));
      describeLod();
    }
    requestRender();

    await refreshZones();
    if (S.info.sim) {
      try { buildSim(await getJson('api/sim')); } catch (e) { if (e.status !== 404) console.warn('sim:', e.message); }
    }
    if (S.info.traverse) {
      try { buildTraverse(await timed('traverse_fetch', () => getJson('api/traverse'))); } catch (e) { console.warn('traverse:', e.message); }
    }
    const trunc = S.graph && S.graph.truncated ? ` (edges truncated to ${S.graph.edges.length})` : '';
    setStatus(`ready${trunc}: click the terrain to set the start, then the goal`);
    api.ready = true;
  } catch (e) {
    api.error = e.message;
    setStatus(`cannot load from the server: ${e.message}`, 'error');
  }
}
main();
