// Shared pieces of the browser tests of the viewer (web/): a `trg serve` child process, Debian's
// chromium through playwright-core from web/node_modules, checks that log and fail with a reason.
import { spawn, spawnSync } from 'node:child_process';
import { createRequire } from 'node:module';
import { existsSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

export const ROOT = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');
export const WEB = join(ROOT, 'web', 'dist');
const CHROMIUM = '/usr/bin/chromium';

const t0 = Date.now();
export const log = (...a) => console.log(`[${((Date.now() - t0) / 1000).toFixed(1)} s]`, ...a);

const children = [];
let browser = null, finished = false;
function killAll() {
  for (const c of children) if (c.exitCode === null && c.signalCode === null) { try { c.kill('SIGTERM'); } catch { /* gone */ } }
}
process.on('exit', killAll);
for (const sig of ['SIGINT', 'SIGTERM']) process.on(sig, () => { killAll(); process.exit(1); });

export async function finish(code, message) {
  if (finished) return;
  finished = true;
  if (message) (code ? console.error : console.log)(message);
  try { if (browser) await Promise.race([browser.close(), new Promise((r) => setTimeout(r, 5000))]); } catch { /* ignore */ }
  killAll();
  process.exit(code);
}
export const fail = (msg) => finish(1, `FAIL: ${msg}`);
export function check(cond, msg) {
  if (!cond) throw new Error(msg);
  log(`ok   ${msg}`);
}

/** exits with a failure after `seconds`, and on an unhandled rejection */
export function deadline(seconds) {
  setTimeout(() => fail(`timed out after ${seconds} s`), seconds * 1000).unref();
  process.on('unhandledRejection', (e) => fail(e && e.stack ? e.stack : String(e)));
}

/** runs `cli args` to completion (a CLI step before the server); throws with its stderr on failure */
export function runCli(cli, args, okCodes = [0]) {
  log(`running trg ${args.join(' ')}`);
  const r = spawnSync(cli, args, { cwd: ROOT, encoding: 'utf8', timeout: 120000 });
  if (r.error) throw new Error(`cannot run ${cli}: ${r.error.message}`);
  if (!okCodes.includes(r.status)) throw new Error(`trg ${args[0]} exited ${r.status ?? r.signal}: ${(r.stderr || '').trim()}`);
  return r;
}

/** starts `cli serve ...args --port 0 --web web/dist`; resolves to its URL once it listens */
export function startServer(cli, args) {
  const all = ['serve', ...args, '--port', '0', '--web', WEB];
  log(`starting ${cli} ${all.join(' ')}`);
  const server = spawn(cli, all, { cwd: ROOT, stdio: ['ignore', 'pipe', 'pipe'] });
  children.push(server);
  let out = '', err = '';
  return new Promise((res, rej) => {
    const timer = setTimeout(() => rej(new Error(`server printed no "listening on" line within 90 s; stderr: ${err}`)), 90000);
    server.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/listening on (http:\/\/[^\s]+)/);
      if (m) { clearTimeout(timer); res(m[1].replace(/\/$/, '')); }
    });
    server.stderr.on('data', (d) => { err += d; });
    server.on('error', (e) => { clearTimeout(timer); rej(new Error(`cannot start ${cli}: ${e.message}`)); });
    server.on('exit', (code, sig) => { clearTimeout(timer); rej(new Error(`server exited (${code ?? sig}) before listening: ${err.trim()}`)); });
  });
}

/** the page checks every browser test makes first: chromium, the built page, the trg command */
export function preflight(cli) {
  if (!existsSync(CHROMIUM)) return `${CHROMIUM} is missing: install Debian's chromium (scripts/install-deps does) to run the browser test`;
  if (!existsSync(join(WEB, 'index.html'))) return `${WEB}/index.html is missing: build the page with \`make web\``;
  if (!existsSync(cli)) return `trg command not found at ${cli}`;
  return '';
}

/** a headless chromium page (1280 x 800) whose errors are collected in page.errors */
export async function openPage() {
  let chromium;
  try {
    ({ chromium } = createRequire(join(ROOT, 'web', 'package.json'))('playwright-core'));
  } catch (e) {
    throw new Error(`playwright-core not found in web/node_modules (run \`make web\`): ${e.message}`);
  }
  browser = await chromium.launch({
    executablePath: CHROMIUM,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking'],
    timeout: 30000,
  });
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  page.errors = [];
  page.on('pageerror', (e) => page.errors.push(e.message));
  page.on('console', (m) => { if (m.type() === 'error') page.errors.push(m.text()); });
  return page;
}

/** loads url and waits for the viewer to be ready (or to report an error) */
export async function loadViewer(page, url) {
  await page.goto(url, { timeout: 30000 });
  await page.waitForFunction(() => window.__trg && (window.__trg.ready || window.__trg.error), null, { timeout: 90000 });
  return page.evaluate(() => window.__trg.error);
}

/** waits until the page has rendered a frame after now (renders happen on demand) */
export async function waitRendered(page) {
  const r0 = await page.evaluate(() => { window.__trg.requestRender(); return window.__trg.renders; });
  await page.waitForFunction((r) => window.__trg.renders > r, r0, { timeout: 10000 });
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
}
