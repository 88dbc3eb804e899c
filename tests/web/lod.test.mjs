// Browser test of the viewer's level of detail for big graphs: with ?tile_edges=1000 the olinda
// graph (about 78 k edges) counts as big, so the page must not fetch it whole but drape the
// server's risk tiles over the terrain, finer tiles over the view when zoomed in, and the real
// edges and nodes of the view once it holds fewer than ?box_edges; #lod says which.
//
//   node tests/web/lod.test.mjs [TRG_CLI] [SCREENSHOT.png]
import { mkdirSync, writeFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { ROOT, check, deadline, fail, finish, loadViewer, log, openPage, preflight, startServer, waitRendered } from './harness.mjs';

const CLI = resolve(process.argv[2] || process.env.TRG_CLI || join(ROOT, 'build', 'trg'));
const SHOT = resolve(process.argv[3] || join(ROOT, 'build', 'viewer_lod.png'));
const MAP = join(ROOT, 'data', 'olinda_50m.tif');
deadline(200);

async function settle(page) {
  await page.waitForFunction(() => !window.__trg.lod.busy, null, { timeout: 60000 });
  await waitRendered(page);
}

async function main() {
  const why = preflight(CLI);
  if (why) return fail(why);
  const url = await startServer(CLI, ['--map', MAP]);
  const page = await openPage();
  const requests = [];
  page.on('request', (r) => requests.push(r.url()));
  const loadError = await loadViewer(page, url + '/?max_side=256&tile_edges=1000&box_edges=8000');
  check(!loadError, `page loaded${loadError ? ` (error: ${loadError})` : ''}`);
  const info = await page.evaluate(() => fetch('api/info').then((r) => r.json()));
  const E = info.graph.edges;
  check(E > 1000 && info.tiles.max_zoom === 3, `the graph has ${E} edges (over tile_edges), tiles to zoom ${info.tiles.max_zoom}`);
  await settle(page);

  // whole map: the coarse tiles only, no dump of the graph
  let lod = await page.evaluate(() => ({ mode: window.__trg.lod.mode, tiles: window.__trg.lod.tiles }));
  const tileUrls = requests.filter((u) => u.includes('/api/tiles/'));
  check(lod.mode === 'tiles' && lod.tiles === 16 && tileUrls.length === 16 && tileUrls.every((u) => /\/api\/tiles\/2\/[0-3]\/[0-3]\.png/.test(u)),
    `the whole map is drawn from the 16 tiles of zoom 2 (${tileUrls.length} requested)`);
  check(!requests.some((u) => /\/api\/graph(\?|$)/.test(u)), 'the graph is not fetched whole');
  let line = (await page.textContent('#lod')).trim();
  check(/risk tiles/.test(line) && line.includes(E.toLocaleString('en-US')), `#lod says so: "${line}"`);
  await page.click('#view2d');
  await settle(page);
  const tilesShot = await page.locator('#view').screenshot();

  // zoomed in to 20 m: finer tiles over the view
  const n0 = requests.length;
  await page.evaluate(() => window.__trg.lod.zoomTo(25, 25, 20));
  await page.waitForFunction(() => window.__trg.lod.z === 3, null, { timeout: 30000 });
  await settle(page);
  lod = await page.evaluate(() => ({ mode: window.__trg.lod.mode, z: window.__trg.lod.z, detail: window.__trg.lod.detailTiles }));
  const fine = requests.slice(n0).filter((u) => u.includes('/api/tiles/3/'));
  check(lod.mode === 'tiles' && lod.detail >= 4 && lod.detail <= 16 && fine.length === lod.detail,
    `at 20 m across: ${lod.detail} tiles of zoom 3 over the view`);
  line = (await page.textContent('#lod')).trim();
  check(/zoom 3/.test(line), `#lod: "${line}"`);

  // 12 m across: few enough edges for the edges themselves
  await page.evaluate(() => window.__trg.lod.zoomTo(25, 25, 12));
  await page.waitForFunction(() => window.__trg.lod.mode === 'edges', null, { timeout: 30000 });
  await settle(page);
  const box = await page.evaluate(() => window.__trg.lod.box);
  const shown = await page.evaluate(() => window.__trg.lod.shown);
  const direct = await page.evaluate((b) => fetch(`api/graph?box=${b.join(',')}&max_edges=1000000`).then((r) => r.json()), box.box);
  check(shown > 100 && shown === direct.edges_in_box && !box.truncated,
    `zoomed to 12 m: the ${shown} edges with an end in the box are drawn (the server counts ${direct.edges_in_box})`);
  line = (await page.textContent('#lod')).trim();
  check(/edges and .* nodes in view/.test(line), `#lod: "${line}"`);
  const edgesShot = await page.locator('#view').screenshot();
  check(!edgesShot.equals(tilesShot), 'the picture changed');

  // a keep-out square in the view: the view's edges and the coarse tiles are fetched again at the
  // graph's new revision, without the square's edges
  const n1 = requests.length;
  const rev = await page.evaluate(async () => {
    const sq = { type: 'Polygon', coordinates: [[[23, 23], [27, 23], [27, 27], [23, 27], [23, 23]]] };
    const r = await fetch('api/zones?kind=keep_out', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(sq) });
    if (!r.ok) return -1;
    await window.__trg.refreshGraph();
    return window.__trg.graphRevision;
  });
  await settle(page);
  const after = await page.evaluate(() => window.__trg.lod.shown);
  const redrawn = requests.slice(n1).filter((u) => u.includes('/api/tiles/2/') && u.includes(`v=${rev}`));
  check(rev > 0 && after < shown && redrawn.length === 16,
    `after a keep-out zone: ${shown} -> ${after} edges in view, the 16 coarse tiles fetched again at revision ${rev} (${redrawn.length})`);
  await page.evaluate(async () => { await fetch('api/zones', { method: 'DELETE' }); await window.__trg.refreshGraph(); });
  await settle(page);

  // back out: tiles again, the edges gone
  await page.evaluate(() => window.__trg.lod.zoomTo(25, 25, 50));
  await page.waitForFunction(() => window.__trg.lod.mode === 'tiles', null, { timeout: 30000 });
  await settle(page);
  check((await page.evaluate(() => window.__trg.lod.shown)) === 0, 'zoomed out: tiles again, no edges drawn');
  check(page.errors.length === 0, `no page errors${page.errors.length ? `: ${page.errors.join('; ')}` : ''}`);
  mkdirSync(dirname(SHOT), { recursive: true });
  await page.evaluate(() => window.__trg.lod.zoomTo(25, 25, 20));
  await settle(page);
  writeFileSync(SHOT, await page.screenshot());
  log(`screenshot ${SHOT}`);
  await finish(0, 'PASS: viewer shows a big graph by level of detail');
}

main().catch((e) => fail(e && e.message ? e.message : String(e)));
