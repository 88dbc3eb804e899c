// Browser test of the viewer page (web/) against a real `trg serve`, driving Debian's chromium
// through playwright-core (resolved from web/node_modules, installed by `make web`).
//
//   node tests/web/viewer.test.mjs [TRG_CLI] [SCREENSHOT.png]
//
// TRG_CLI defaults to $TRG_CLI, then build/trg; the screenshot to build/viewer.png. Exit code 0
// when every check passes, 1 otherwise (a missing chromium or unbuilt page is a failure too).
import { spawn } from 'node:child_process';
import { createRequire } from 'node:module';
import { existsSync, mkdirSync, writeFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const ROOT = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');
const CLI = resolve(process.argv[2] || process.env.TRG_CLI || join(ROOT, 'build', 'trg'));
const SHOT = resolve(process.argv[3] || join(ROOT, 'build', 'viewer.png'));
const MAP = join(ROOT, 'data', 'olinda_50m.tif');
const WEB = join(ROOT, 'web', 'dist');
const CHROMIUM = '/usr/bin/chromium';
const TIMEOUT_S = 120;

let server = null, browser = null, finished = false;
const t0 = Date.now();
const log = (...a) => console.log(`[${((Date.now() - t0) / 1000).toFixed(1)} s]`, ...a);

function killServer() {
  if (server && server.exitCode === null && server.signalCode === null) {
    try { server.kill('SIGTERM'); } catch { /* gone */ }
  }
}
process.on('exit', killServer);
for (const sig of ['SIGINT', 'SIGTERM']) process.on(sig, () => { killServer(); process.exit(1); });

async function finish(code, message) {
  if (finished) return;
  finished = true;
  if (message) (code ? console.error : console.log)(message);
  try { if (browser) await Promise.race([browser.close(), new Promise((r) => setTimeout(r, 5000))]); } catch { /* ignore */ }
  killServer();
  process.exit(code);
}
const fail = (msg) => finish(1, `FAIL: ${msg}`);
function check(cond, msg) {
  if (!cond) throw new Error(msg);
  log(`ok   ${msg}`);
}

setTimeout(() => fail(`timed out after ${TIMEOUT_S} s`), TIMEOUT_S * 1000);
process.on('unhandledRejection', (e) => fail(e && e.stack ? e.stack : String(e)));

function startServer() {
  const [cmd, args] = [CLI, ['serve', '--map', MAP, '--port', '0', '--web', WEB]];
  log(`starting ${cmd} ${args.join(' ')}`);
  server = spawn(cmd, args, { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
  let out = '', err = '';
  return new Promise((res, rej) => {
    const timer = setTimeout(() => rej(new Error(`server printed no "listening on" line within 60 s; stderr: ${err}`)), 60000);
    server.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/listening on (http:\/\/[^\s]+)/);
      if (m) { clearTimeout(timer); res(m[1].replace(/\/$/, '')); }
    });
    server.stderr.on('data', (d) => { err += d; });
    server.on('error', (e) => { clearTimeout(timer); rej(new Error(`cannot start ${cmd}: ${e.message}`)); });
    server.on('exit', (code, sig) => { clearTimeout(timer); rej(new Error(`server exited (${code ?? sig}) before listening: ${err.trim()}`)); });
  });
}

async function main() {
  if (!existsSync(CHROMIUM))
    return fail(`${CHROMIUM} is missing: install Debian's chromium (scripts/install-deps does) to run the browser test`);
  if (!existsSync(join(WEB, 'index.html'))) return fail(`${WEB}/index.html is missing: build the page with \`make web\``);
  if (!existsSync(CLI)) return fail(`trg command not found at ${CLI}`);
  let chromium;
  try {
    ({ chromium } = createRequire(join(ROOT, 'web', 'package.json'))('playwright-core'));
  } catch (e) {
    return fail(`playwright-core not found in web/node_modules (run \`make web\`): ${e.message}`);
  }

  const url = await startServer();
  log(`server at ${url}`);
  browser = await chromium.launch({
    executablePath: CHROMIUM,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking'],
    timeout: 30000,
  });
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const pageErrors = [];
  page.on('pageerror', (e) => pageErrors.push(e.message));
  page.on('console', (m) => { if (m.type() === 'error') pageErrors.push(m.text()); });

  await page.goto(url + '/?max_side=256', { timeout: 30000 }); // a lighter mesh: software WebGL
  await page.waitForFunction(() => window.__trg && (window.__trg.ready || window.__trg.error), null, { timeout: 60000 });
  const loadError = await page.evaluate(() => window.__trg.error);
  check(!loadError, `page loaded terrain and graph${loadError ? ` (error: ${loadError})` : ''}`);
  log(`load steps (ms): ${JSON.stringify(await page.evaluate(() => window.__trg.timings))}`);
  check(pageErrors.length === 0, `no page errors${pageErrors.length ? `: ${pageErrors.join('; ')}` : ''}`);

  // 2D top view, north up
  await page.click('#view2d');
  await waitRendered(page);
  const before = await page.locator('#view').screenshot();

  // start (5, 25) and goal (45, 5) by clicking the terrain
  const a = await page.evaluate(() => window.__trg.worldToScreen(5, 25));
  const b = await page.evaluate(() => window.__trg.worldToScreen(45, 5));
  await page.mouse.click(a.x, a.y);
  await page.mouse.click(b.x, b.y);
  await page.waitForFunction(() => window.__trg.plans.length >= 1, null, { timeout: 30000 });
  const st = await page.evaluate(() => window.__trg.state);
  check(st.start && Math.hypot(st.start[0] - 5, st.start[1] - 25) < 0.3 && st.goal && Math.hypot(st.goal[0] - 45, st.goal[1] - 5) < 0.3,
    `clicks set start ${JSON.stringify(st.start)} and goal ${JSON.stringify(st.goal)} near (5, 25) and (45, 5)`);
  const p3 = await page.evaluate(() => window.__trg.plans[window.__trg.plans.length - 1]);
  check(p3.status === 'found' && p3.path.length >= 2, `a path is found with Gamma ${p3.safety} (${p3.status}: ${p3.message || ''})`);
  await waitRendered(page);
  const after = await page.locator('#view').screenshot();
  check(!before.equals(after), 'the canvas changed once the path was drawn');
  const metricLen = Number(await page.locator('#metrics .metric-row .m-length').first().textContent());
  const metricW = Number(await page.locator('#metrics .metric-row .m-risk').first().textContent());
  check(Number.isFinite(metricLen) && Math.abs(metricLen - p3.metrics.length_m) < 0.01 && Number.isFinite(metricW),
    `#metrics shows L_path = ${metricLen} m, W = ${metricW}`);

  // the slider to 10: a new plan, a different path
  const n = await page.evaluate(() => window.__trg.plans.length);
  await page.locator('#gamma').fill('10');
  await page.waitForFunction((n0) => window.__trg.plans.slice(n0).some((p) => p.safety === 10), n, { timeout: 30000 });
  const p10 = await page.evaluate(() => window.__trg.plans.filter((p) => p.safety === 10).pop());
  check((await page.textContent('#gamma-value')).trim() === '10', '#gamma-value shows 10');
  check(p10.status === 'found' && (Math.abs(p10.metrics.length_m - p3.metrics.length_m) > 1e-3 ||
    Math.abs(p10.metrics.normalised_risk - p3.metrics.normalised_risk) > 1e-6),
  `Gamma 10 replans to a different path: ${p10.metrics.length_m.toFixed(2)} m, W ${p10.metrics.normalised_risk.toFixed(4)} ` +
    `(Gamma ${p3.safety}: ${p3.metrics.length_m.toFixed(2)} m, W ${p3.metrics.normalised_risk.toFixed(4)})`);
  await page.waitForFunction(() => document.querySelector('#metrics .metric-row')?.dataset.gamma === '10', null, { timeout: 10000 });

  // a goal off the map: the status panel says why
  await page.evaluate(() => window.__trg.setStartGoal([5, 25], [500, 500]));
  const status = (await page.textContent('#status')).trim();
  check(/no path|error/i.test(status) && (await page.getAttribute('#status', 'class')).includes('error'), `an off-map goal is reported: "${status}"`);
  await page.evaluate(() => window.__trg.setStartGoal([5, 25], [45, 5]));

  // compare: Gamma 1, 3, 10 side by side
  await page.click('#btn-compare');
  await page.waitForFunction(() => window.__trg.state.mode === 'compare' && window.__trg.compare.length === 3, null, { timeout: 30000 });
  const cmp = await page.evaluate(() => window.__trg.compare);
  check(cmp.every((p) => p.status === 'found'), 'compare: all three plans found');
  const rows = await page.$$eval('#metrics .metric-row', (els) => els.map((e) => ({
    gamma: Number(e.dataset.gamma), length: Number(e.querySelector('.m-length').textContent),
    w: Number(e.querySelector('.m-risk').textContent), ms: Number(e.querySelector('.m-time').textContent),
  })));
  check(rows.length === 3 && rows.map((r) => r.gamma).join() === '1,3,10' && rows.every((r) => r.length > 0 && Number.isFinite(r.w) && Number.isFinite(r.ms)),
    `#metrics lists three paths: ${rows.map((r) => `Gamma ${r.gamma}: ${r.length} m, W ${r.w}, ${r.ms} ms`).join('; ')}`);
  const [c1, , c10] = cmp;
  check(c1.metrics.length_m <= c10.metrics.length_m + 1e-6 && c1.metrics.normalised_risk >= c10.metrics.normalised_risk - 1e-6,
    'the conservative path is no shorter and no riskier than the optimistic one');
  // zones (issue 16): a keep-out square POSTed to the server is drawn from GET api/zones; DELETE clears it
  const zoneStatus = await page.evaluate(async () => {
    const sq = { type: 'Polygon', coordinates: [[[22, 17], [28, 17], [28, 33], [22, 33], [22, 17]]] };
    const r = await fetch('api/zones?kind=keep_out', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(sq) });
    await window.__trg.refreshZones();
    return r.status;
  });
  const z1 = await page.evaluate(() => window.__trg.zones);
  check(zoneStatus === 200 && z1.lines === 1 && z1.counts.keep_out === 1,
    `a POSTed keep-out square is drawn (POST ${zoneStatus}, ${z1.lines} zone line(s), ${JSON.stringify(z1.counts)})`);
  check((await page.textContent('#zones-info')).includes('1 keep_out'), '#zones-info names the keep-out zone');
  await page.evaluate(async () => { await fetch('api/zones', { method: 'DELETE' }); await window.__trg.refreshZones(); });
  const z0 = await page.evaluate(() => window.__trg.zones);
  check(z0.lines === 0 && z0.features.length === 0, `DELETE api/zones clears the drawing (${z0.lines} zone lines)`);
  // the polygon tool: four corners clicked, a double-click closes and POSTs it; 'clear zones' DELETEs.
  // The graph drawn is fetched again at the new revision: the square's edges go, and come back
  const inner = [22.5, 17.5, 27.5, 32.5];
  const g0 = await page.evaluate((b) => ({ rev: window.__trg.graphRevision, edges: window.__trg.drawnEdges, inside: window.__trg.drawnEdgesIn(b) }), inner);
  await page.click('#zone-draw');
  for (const [x, y] of [[22, 17], [28, 17], [28, 33], [22, 33]]) {
    const q = await page.evaluate(([x, y]) => window.__trg.worldToScreen(x, y), [x, y]);
    await page.mouse.click(q.x, q.y);
  }
  const q4 = await page.evaluate(() => window.__trg.worldToScreen(22, 33));
  await page.mouse.dblclick(q4.x, q4.y);
  await page.waitForFunction(() => window.__trg.zones && window.__trg.zones.lines === 1, null, { timeout: 30000 });
  const drawn = await page.evaluate(() => window.__trg.zones.features[0]);
  const ring = drawn.geometry.coordinates[0];
  check(drawn.properties.kind === 'keep_out' && ring.length === 5 && Math.abs(ring[1][0] - 28) < 0.5 && Math.abs(ring[1][1] - 17) < 0.5,
    `the polygon tool sends the clicked square (${JSON.stringify(ring)})`);
  check(await page.evaluate(() => window.__trg.zones.hatch) > 5, 'the keep-out square is drawn hatched');
  await page.waitForFunction((r) => window.__trg.graphRevision > r, g0.rev, { timeout: 30000 });
  const g1 = await page.evaluate((b) => ({ rev: window.__trg.graphRevision, edges: window.__trg.drawnEdges, inside: window.__trg.drawnEdgesIn(b) }), inner);
  check(g0.inside > 0 && g1.inside === 0 && g1.edges < g0.edges,
    `the graph is drawn again after the zone: ${g0.edges} -> ${g1.edges} edges, ${g0.inside} -> ${g1.inside} with an end inside the square (revision ${g0.rev} -> ${g1.rev})`);
  await page.click('#zones-clear');
  await page.waitForFunction(() => window.__trg.zones && window.__trg.zones.lines === 0, null, { timeout: 30000 });
  check(true, "'clear zones' removes it");
  await page.waitForFunction((r) => window.__trg.graphRevision > r, g1.rev, { timeout: 30000 });
  const g2 = await page.evaluate((b) => ({ edges: window.__trg.drawnEdges, inside: window.__trg.drawnEdgesIn(b) }), inner);
  check(g2.inside > 0 && g2.edges > g1.edges, `clearing it draws the given-back edges (${g1.edges} -> ${g2.edges}, ${g2.inside} inside the square)`);
  check(pageErrors.length === 0, `still no page errors${pageErrors.length ? `: ${pageErrors.join('; ')}` : ''}`);

  await waitRendered(page);
  mkdirSync(dirname(SHOT), { recursive: true });
  writeFileSync(SHOT, await page.screenshot());
  log(`screenshot ${SHOT}`);
  await finish(0, `PASS: viewer plans and replans (${((Date.now() - t0) / 1000).toFixed(1)} s)`);
}

/** waits until the page has rendered a frame after now (renders happen on demand) */
async function waitRendered(page) {
  const r0 = await page.evaluate(() => { window.__trg.requestRender(); return window.__trg.renders; });
  await page.waitForFunction((r) => window.__trg.renders > r, r0, { timeout: 10000 });
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
}

main().catch((e) => fail(e && e.message ? e.message : String(e)));
