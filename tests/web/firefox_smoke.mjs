// Firefox smoke test of the browser client (web/): sign in, open a visit, the 3D and the
// reslice views render non-blank, against a real `skinmap serve`. Firefox runs on a
// virtual X display (Xvfb, for software WebGL) and is driven over
// WebDriver BiDi with a small client of our own (playwright-core's BiDi driver needs
// commands Firefox ESR 153 lacks). Run with `node --experimental-websocket` (Node 20).
// Exit 77 (ctest SKIP), saying why, without Firefox, Xvfb, a WebSocket client or web/node_modules.
// Environment: SKINMAP_BINARY (required), SKINMAP_FIREFOX (default /usr/bin/firefox-esr),
// SKINMAP_WEB_ARTIFACTS (screenshots).
import { execFile, spawn } from 'node:child_process';
import { createHash } from 'node:crypto';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { promisify } from 'node:util';

const run = promisify(execFile);
const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const webDir = path.join(root, 'web');
const firefoxPath = process.env.SKINMAP_FIREFOX || ['/usr/bin/firefox-esr', '/usr/bin/firefox'].find((p) => fs.existsSync(p));
const skip = (why) => { console.log(`SKIP: ${why}`); process.exit(77); };
if (!firefoxPath || !fs.existsSync(firefoxPath)) skip('no Firefox (Debian: apt-get install firefox-esr; deploy/install-deps.sh installs it)');
const xvfbPath = ['/usr/bin/Xvfb'].find((p) => fs.existsSync(p));
if (!xvfbPath) skip('no Xvfb (apt-get install xvfb): headless Firefox has no WebGL without a GPU, so the 3D view could not be checked');
if (typeof WebSocket === 'undefined') skip('this Node.js has no WebSocket client (Node 20.10+ with --experimental-websocket, or Node 22)');
if (!fs.existsSync(path.join(webDir, 'node_modules', '.bin', 'vite'))) skip('web/node_modules is missing (run `npm ci` in web/)');
const skinmap = process.env.SKINMAP_BINARY;
if (!skinmap || !fs.existsSync(skinmap)) { console.error('SKINMAP_BINARY must name the skinmap binary'); process.exit(2); }

const artifacts = process.env.SKINMAP_WEB_ARTIFACTS || fs.mkdtempSync(path.join(os.tmpdir(), 'skinmap-web-artifacts-'));
fs.mkdirSync(artifacts, { recursive: true });
const work = fs.mkdtempSync(path.join(os.tmpdir(), 'skinmap-firefox-'));
const t0 = Date.now();
const log = (...a) => console.log(`[${((Date.now() - t0) / 1000).toFixed(1)} s]`, ...a);
let passed = 0, failed = 0;
function check(cond, what) {
  if (cond) { passed++; log(`ok: ${what}`); } else { failed++; log(`FAILED: ${what}`); throw new Error(what); }
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// A minimal WebDriver BiDi session: commands by id, events ignored.
class Bidi {
  static async connect(url) {
    const ws = new WebSocket(url);
    await new Promise((resolve, reject) => { ws.onopen = resolve; ws.onerror = () => reject(new Error(`cannot connect to ${url}`)); });
    return new Bidi(ws);
  }
  constructor(ws) {
    this.ws = ws; this.next = 1; this.waiting = new Map();
    ws.onmessage = (ev) => {
      const msg = JSON.parse(ev.data);
      const w = msg.id !== undefined && this.waiting.get(msg.id);
      if (!w) return;
      this.waiting.delete(msg.id);
      if (msg.type === 'error') w.reject(new Error(`${w.method}: ${msg.error}: ${msg.message}`)); else w.resolve(msg.result);
    };
  }
  send(method, params = {}) {
    const id = this.next++;
    this.ws.send(JSON.stringify({ id, method, params }));
    return new Promise((resolve, reject) => this.waiting.set(id, { resolve, reject, method }));
  }
}

// Headless Firefox finds no GL driver on a machine without a GPU, so the 3D view would
// have no WebGL; on a virtual X display (Xvfb) it uses Mesa's software rasterizer.
async function startXvfb() {
  for (let n = 90 + (process.pid % 50); n < 190; n++) {
    if (fs.existsSync(`/tmp/.X11-unix/X${n}`) || fs.existsSync(`/tmp/.X${n}-lock`)) continue;
    const proc = spawn(xvfbPath, [`:${n}`, '-screen', '0', '1280x1024x24', '-nolisten', 'tcp'], { stdio: 'ignore' });
    for (let i = 0; i < 50 && !fs.existsSync(`/tmp/.X11-unix/X${n}`); i++) await sleep(100);
    if (fs.existsSync(`/tmp/.X11-unix/X${n}`)) return { proc, display: `:${n}` };
    proc.kill();
  }
  throw new Error('Xvfb found no free display');
}

async function startFirefox(display) {
  const profile = path.join(work, 'profile');
  fs.mkdirSync(profile);
  // Quiet, offline-friendly profile: no updates, telemetry or first-run pages.
  fs.writeFileSync(path.join(profile, 'user.js'), [
    'user_pref("app.update.enabled", false);', 'user_pref("datareporting.policy.dataSubmissionEnabled", false);',
    'user_pref("toolkit.telemetry.reportingpolicy.firstRun", false);', 'user_pref("browser.shell.checkDefaultBrowser", false);',
    'user_pref("browser.startup.homepage_override.mstone", "ignore");', 'user_pref("remote.prefs.recommended", true);',
    // Headless Firefox has no GPU here: let WebGL run on Mesa's software rasterizer.
    'user_pref("webgl.force-enabled", true);', 'user_pref("webgl.forbid-software", false);', 'user_pref("gfx.webrender.software", true);'].join('\n'));
  const proc = spawn(firefoxPath, ['--remote-debugging-port=0', '--profile', profile, '--no-remote', 'about:blank'],
    { stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, HOME: work, DISPLAY: display, MOZ_CRASHREPORTER_DISABLE: '1', LIBGL_ALWAYS_SOFTWARE: '1' } });
  let err = '';
  const url = await new Promise((resolve, reject) => {
    const onData = (d) => { err += d; const m = err.match(/WebDriver BiDi listening on (ws:\/\/[^\s]+)/); if (m) resolve(m[1]); };
    proc.stderr.on('data', onData); proc.stdout.on('data', onData);
    proc.on('exit', (c) => reject(new Error(`firefox exited with ${c}: ${err.slice(-1000)}`)));
    setTimeout(() => reject(new Error(`firefox printed no BiDi address in 60 s: ${err.slice(-1000)}`)), 60000);
  });
  return { proc, url: `${url.replace(/\/$/, '')}/session`, log: () => err };
}

let server = null, firefox = null, bidi = null, context = null, xvfb = null;
try {
  const dist = path.join(work, 'dist');
  const sessionDir = path.join(work, 'session');
  log('building the client and simulating a session');
  await Promise.all([
    run(path.join(webDir, 'node_modules', '.bin', 'vite'), ['build', '--outDir', dist, '--emptyOutDir', '--logLevel', 'warn'], { cwd: webDir }),
    run(skinmap, ['-q', 'simulate', '--out', sessionDir, '--length-mm', '10', '--seed', '3'])]);
  const tar = path.join(work, 'session.tar.gz');
  await run('tar', ['czf', tar, '-C', sessionDir, '.']);
  const data = path.join(work, 'data');
  const token = (await run(skinmap, ['clinic', 'add', 'Firefox clinic', '--data', data])).stdout.trim();
  const proc = spawn(skinmap, ['serve', '--data', data, '--port', '0', '--web', dist], { stdio: ['ignore', 'pipe', 'pipe'] });
  let serr = '';
  proc.stderr.on('data', (d) => { serr += d; });
  const base = await new Promise((resolve, reject) => {
    let out = '';
    proc.stdout.on('data', (d) => { out += d; const m = out.match(/https?:\/\/[^\s]+/); if (m) resolve(m[0].replace(/\/?$/, '/')); });
    proc.on('exit', (c) => reject(new Error(`skinmap serve exited with ${c}: ${serr}`)));
  });
  server = { proc, stderr: () => serr };

  // The session goes in through the API; the browser checks only what it shows.
  const auth = { Authorization: `Bearer ${token}`, 'Content-Type': 'application/json' };
  const api = async (method, p, body) => (await fetch(`${base}api/v1${p}`, { method, headers: auth, body: body && JSON.stringify(body) })).json();
  const patient = await api('POST', '/patients', { external_id: 'FF-1' });
  const visit = await api('POST', `/patients/${patient.id}/visits`, { label: 'baseline' });
  const bytes = fs.readFileSync(tar);
  const upload = await api('POST', `/visits/${visit.id}/uploads`, { size: bytes.length, sha256: createHash('sha256').update(bytes).digest('hex'), then_queue: 'reconstruct' });
  const put = await fetch(`${base}api/v1/uploads/${upload.id}`, { method: 'PUT', headers: { Authorization: auth.Authorization, 'Upload-Offset': '0' }, body: bytes });
  const { job } = await put.json();
  xvfb = await startXvfb();
  firefox = await startFirefox(xvfb.display);
  log(`Firefox BiDi at ${firefox.url}`);
  bidi = await Bidi.connect(firefox.url);
  const session = await bidi.send('session.new', { capabilities: {} });
  log(`${session.capabilities.browserName} ${session.capabilities.browserVersion}`);
  ({ context } = await bidi.send('browsingContext.create', { type: 'tab' }));
  await bidi.send('browsingContext.setViewport', { context, viewport: { width: 1280, height: 900 } });
  const evaluate = async (expression) => {
    const r = await bidi.send('script.evaluate', { expression, target: { context }, awaitPromise: true, resultOwnership: 'none' });
    if (r.type === 'exception') throw new Error(`page: ${r.exceptionDetails.text}`);
    return r.result.value;
  };
  const waitFor = async (expression, what, ms = 60000) => {
    for (const end = Date.now() + ms; ;) {
      if (await evaluate(`Boolean(${expression})`)) return;
      if (Date.now() > end) throw new Error(`timed out waiting for ${what}; page says: ${await evaluate('document.querySelector("main") ? document.querySelector("main").innerText.slice(0, 300) : ""')}`);
      await sleep(250);
    }
  };
  // Non-background share of an element as Firefox paints it (a screenshot, decoded in the page).
  const nonBlank = async (selector, name) => {
    const rect = JSON.parse(await evaluate(`JSON.stringify(document.querySelector(${JSON.stringify(selector)}).getBoundingClientRect())`));
    const shot = await bidi.send('browsingContext.captureScreenshot', { context, clip: { type: 'box', x: rect.x, y: rect.y, width: rect.width, height: rect.height } });
    fs.writeFileSync(path.join(artifacts, `firefox-${name}.png`), Buffer.from(shot.data, 'base64'));
    return evaluate(`(async () => {
      const img = new Image(); img.src = 'data:image/png;base64,${shot.data}'; await img.decode();
      const c = document.createElement('canvas'); c.width = img.width; c.height = img.height;
      const g = c.getContext('2d'); g.drawImage(img, 0, 0);
      const d = g.getImageData(0, 0, c.width, c.height).data; const counts = new Map();
      const key = (i) => ((d[i] >> 4) << 8) | ((d[i + 1] >> 4) << 4) | (d[i + 2] >> 4);
      for (let i = 0; i < d.length; i += 4) counts.set(key(i), (counts.get(key(i)) || 0) + 1);
      const bg = [...counts.entries()].sort((a, b) => b[1] - a[1])[0][0];
      let differ = 0; for (let i = 0; i < d.length; i += 4) if (key(i) !== bg) differ++;
      return differ / (d.length / 4);
    })()`);
  };

  await bidi.send('browsingContext.navigate', { context, url: base, wait: 'complete' });
  await waitFor(`document.querySelector('#token')`, 'the sign-in page');
  await evaluate(`(() => { const t = document.querySelector('#token'); t.value = ${JSON.stringify(token)}; t.dispatchEvent(new Event('input', { bubbles: true })); document.querySelector('button[type=submit]').click(); })()`);
  await waitFor(`[...document.querySelectorAll('h1')].some((e) => e.textContent === 'Patients')`, 'the patient list');
  check(await evaluate(`document.body.innerText.includes('FF-1')`), 'signed in with the clinic token; the patient list shows FF-1');
  await evaluate(`location.hash = '#/visits/${visit.id}'`);
  await waitFor(`[...document.querySelectorAll('h1')].some((e) => e.textContent.startsWith('Visit 1'))`, 'the visit page');
  check(true, `the visit page opened: "${await evaluate(`document.querySelector('h1').textContent`)}"`);

  for (const end = Date.now() + 300000; ;) {
    const j = await api('GET', `/jobs/${job.id}`);
    if (j.state === 'succeeded') break;
    if (j.state === 'failed' || j.state === 'cancelled' || Date.now() > end) throw new Error(`job #${job.id}: ${j.state} ${j.error || ''}`);
    await sleep(500);
  }
  await evaluate(`location.hash = '#/jobs/${job.id}/3d'`);
  await waitFor(`document.querySelector('#view3d-status[data-ready=true]') || document.querySelector('main .error')`, 'the 3D view', 180000);
  const error3d = await evaluate(`document.querySelector('main .error') ? document.querySelector('main .error').textContent : ''`);
  check(!error3d, `the 3D view loaded${error3d ? `: ${error3d}` : ''}`);
  await sleep(1000);
  const v3d = await nonBlank('#view3d', '3d');
  check(v3d > 0.02, `Firefox paints the 3D view (${(100 * v3d).toFixed(1)} % of pixels differ from the background)`);
  await evaluate(`location.hash = '#/jobs/${job.id}/reslice'`);
  await waitFor(`document.querySelector('#reslice-canvas[data-generation]') && !document.querySelector('#reslice-status').textContent.startsWith('Reslicing')`, 'the reslice view');
  const vr = await nonBlank('#reslice-canvas', 'reslice');
  check(vr > 0.02, `Firefox paints the reslice (${(100 * vr).toFixed(1)} % of pixels differ from the background)`);
} catch (e) {
  if (!failed) failed++;
  log(`ERROR: ${e.stack || e}`);
  if (server) log(`server stderr (tail): ${server.stderr().slice(-1500)}`);
  if (firefox) log(`firefox log (tail): ${firefox.log().slice(-1500)}`);
} finally {
  if (bidi) { await Promise.race([bidi.send('session.end').catch(() => {}), sleep(3000)]); bidi.ws.close(); }
  if (firefox) { firefox.proc.kill('SIGTERM'); await new Promise((r) => { firefox.proc.on('exit', r); setTimeout(r, 10000); }); }
  if (xvfb) xvfb.proc.kill('SIGTERM');
  if (server) { server.proc.kill('SIGTERM'); await new Promise((r) => { server.proc.on('exit', r); setTimeout(r, 10000); }); }
  fs.rmSync(work, { recursive: true, force: true });
  console.log(`${passed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
}
