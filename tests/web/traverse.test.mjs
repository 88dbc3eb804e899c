// Browser test of the viewer's traverse replay, end to end: `trg plan` a path on olinda, drive it
// with `trg traverse --robot rover` (MuJoCo), serve the run with `trg serve --traverse DIR`, and
// check in chromium that the page shows the outcome, draws the trunk and wheels where the run's
// samples put them, scrubs and plays.
//
//   node tests/web/traverse.test.mjs [TRG_CLI] [SCREENSHOT.png]
import { mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { ROOT, check, deadline, fail, finish, loadViewer, log, openPage, preflight, runCli, startServer, waitRendered } from './harness.mjs';

const CLI = resolve(process.argv[2] || process.env.TRG_CLI || join(ROOT, 'build', 'trg'));
const SHOT = resolve(process.argv[3] || join(ROOT, 'build', 'viewer_traverse.png'));
const MAP = join(ROOT, 'data', 'olinda_50m.tif');
const TMP = join(tmpdir(), `trg_web_traverse_${process.pid}`);
process.on('exit', () => rmSync(TMP, { recursive: true, force: true }));
deadline(240);

const near = (a, b, tol) => Math.abs(a - b) <= tol;

async function main() {
  const why = preflight(CLI);
  if (why) return fail(why);
  mkdirSync(TMP, { recursive: true });
  const pathFile = join(TMP, 'path.json'), runDir = join(TMP, 'run');
  runCli(CLI, ['plan', '--map', MAP, '--start', '5,25', '--goal', '12,22', '--out', pathFile]);
  const r = runCli(CLI, ['traverse', '--map', MAP, '--path', pathFile, '--robot', 'rover', '--seed', '1', '--out', runDir], [0, 3]);
  log(r.stdout.split('\n').filter((l) => l.startsWith('outcome')).join(''));
  const run = JSON.parse(readFileSync(join(runDir, 'run.json'), 'utf8'));
  const csvRows = readFileSync(join(runDir, 'trajectory.csv'), 'utf8').trim().split('\n').length - 1;

  const url = await startServer(CLI, ['--map', MAP, '--traverse', runDir]);
  const page = await openPage();
  const loadError = await loadViewer(page, url + '/?max_side=256');
  check(!loadError, `page loaded${loadError ? ` (error: ${loadError})` : ''}`);
  await page.waitForFunction(() => window.__trg.traverse.ready, null, { timeout: 30000 });
  check(await page.isVisible('#trav'), 'the traverse replay panel is shown');
  const info = (await page.textContent('#trav-info')).trim();
  check((await page.getAttribute('#trav-info', 'data-outcome')) === run.outcome && info.includes(run.outcome) && info.includes('rover'),
    `the outcome is shown: "${info}"`);
  const n = await page.evaluate(() => window.__trg.traverse.count);
  check(n === Math.min(csvRows, 20000) && n >= 10, `all ${csvRows} samples of trajectory.csv are replayed (${n})`);

  await page.click('#view2d');
  await waitRendered(page);
  // sample 0: the trunk and wheels where the file says
  const s0 = await page.evaluate(() => window.__trg.traverse.sample(0));
  let d = await page.evaluate(() => window.__trg.traverse.drawn());
  check(near(d.trunk.x, s0.x, 1e-3) && near(d.trunk.y, s0.y, 1e-3) && near(d.trunk.z, s0.z, 1e-3),
    `at t = ${s0.t} s the trunk is drawn at (${d.trunk.x.toFixed(3)}, ${d.trunk.y.toFixed(3)}, ${d.trunk.z.toFixed(3)}), as sampled`);
  check(d.feet.length === 4 && d.planned_points === run.path.length && d.track_all, `4 wheels, the planned path (${d.planned_points} points) and the track are drawn`);
  const first = await page.locator('#view').screenshot();

  // scrub to the end
  await page.locator('#trav-time').fill(String(n - 1));
  await page.waitForFunction((last) => window.__trg.traverse.index === last, n - 1, { timeout: 10000 });
  const sl = await page.evaluate((i) => window.__trg.traverse.sample(i), n - 1);
  d = await page.evaluate(() => window.__trg.traverse.drawn());
  check(near(d.trunk.x, sl.x, 1e-3) && near(d.trunk.y, sl.y, 1e-3) && near(d.yaw, (sl.yaw_deg * Math.PI) / 180, 1e-6),
    `scrubbed to the last sample (t = ${sl.t} s): trunk at (${d.trunk.x.toFixed(2)}, ${d.trunk.y.toFixed(2)}), yaw ${sl.yaw_deg} deg`);
  const feetNames = Object.keys(sl).filter((k) => k.endsWith('_contact')).map((k) => k.slice(0, -8));
  check(d.feet.every((f, k) => near(f.x, sl[`${feetNames[k]}_x`], 1e-3) && f.contact === (sl[`${feetNames[k]}_contact`] === 1)),
    `the wheels are drawn at their sampled places, coloured by contact (${d.feet.map((f) => (f.contact ? 'on' : 'off')).join(' ')})`);
  check(d.track_points === n, 'the travelled track is drawn up to the current sample');
  const moved = Math.hypot(sl.x - s0.x, sl.y - s0.y);
  check(moved > 1, `the robot moved ${moved.toFixed(2)} m over the run`);
  await waitRendered(page);
  const last = await page.locator('#view').screenshot();
  check(!first.equals(last), 'the picture changed between the first and the last sample');
  const clock = (await page.textContent('#trav-clock')).trim();
  check(clock.startsWith(`t = ${sl.t.toFixed(2)}`), `the clock shows the sample's time: "${clock}"`);

  // play from the start
  await page.evaluate(() => window.__trg.traverse.show(0));
  await page.selectOption('#trav-speed', '1');
  await page.click('#trav-play');
  await page.waitForFunction(() => window.__trg.traverse.index > 5 && window.__trg.traverse.playing &&
    document.querySelector('#trav-play').textContent.trim() === 'pause', null, { timeout: 30000 });
  log('ok   play runs the replay (the button offers pause)');
  await page.click('#trav-play');
  const i1 = await page.evaluate(() => window.__trg.traverse.index);
  await new Promise((res) => setTimeout(res, 500));
  const i2 = await page.evaluate(() => window.__trg.traverse.index);
  check(i1 > 0 && i2 === i1 && !(await page.evaluate(() => window.__trg.traverse.playing)), `pause holds the replay at sample ${i2}`);
  check(page.errors.length === 0, `no page errors${page.errors.length ? `: ${page.errors.join('; ')}` : ''}`);

  mkdirSync(dirname(SHOT), { recursive: true });
  writeFileSync(SHOT, await page.screenshot());
  log(`screenshot ${SHOT}`);
  await finish(0, 'PASS: viewer replays a traverse');
}

main().catch((e) => fail(e && e.message ? e.message : String(e)));
