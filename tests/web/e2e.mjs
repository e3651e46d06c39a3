// End-to-end test of the browser client (web/) in Debian's Chromium, driven by
// playwright-core, against a real `skinmap serve` with a fresh data directory.
// Exit 77 (ctest SKIP) when Chromium or web/node_modules is missing.
// Environment: SKINMAP_BINARY (required), SKINMAP_WEB_ARTIFACTS (screenshots; default a
// temp folder), SKINMAP_CHROMIUM (default /usr/bin/chromium).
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
const chromiumPath = process.env.SKINMAP_CHROMIUM || '/usr/bin/chromium';
const skip = (why) => { console.log(`SKIP: ${why}`); process.exit(77); };
if (!fs.existsSync(chromiumPath)) skip(`no Chromium at ${chromiumPath} (Debian: apt-get install chromium; deploy/install-deps.sh installs it)`);
if (!fs.existsSync(path.join(webDir, 'node_modules', 'playwright-core'))) skip('web/node_modules is missing (run `npm ci` in web/)');
const skinmap = process.env.SKINMAP_BINARY;
if (!skinmap || !fs.existsSync(skinmap)) { console.error('SKINMAP_BINARY must name the skinmap binary'); process.exit(2); }
const { chromium } = await import(path.join(webDir, 'node_modules', 'playwright-core', 'index.mjs'));

const artifacts = process.env.SKINMAP_WEB_ARTIFACTS || fs.mkdtempSync(path.join(os.tmpdir(), 'skinmap-web-artifacts-'));
fs.mkdirSync(artifacts, { recursive: true });
const work = fs.mkdtempSync(path.join(os.tmpdir(), 'skinmap-web-e2e-'));
const data = path.join(work, 'data');
const t0 = Date.now();
const log = (...a) => console.log(`[${((Date.now() - t0) / 1000).toFixed(1)} s]`, ...a);
let passed = 0, failed = 0;
function check(cond, what) {
  if (cond) { passed++; log(`ok: ${what}`); } else { failed++; log(`FAILED: ${what}`); throw new Error(what); }
}
// A failure that leaves the page usable: counted (the test fails), and the rest still runs.
function checkAndGoOn(cond, what) {
  if (cond) { passed++; log(`ok: ${what}`); } else { failed++; log(`FAILED: ${what}`); }
}

async function makeBundle(name, visit) {
  const dir = path.join(work, name);
  await run(skinmap, ['simulate', '--out', dir, '--length-mm', '10', '--seed', '2', '--visit', String(visit)]);
  const tar = path.join(work, `${name}.tar.gz`);
  await run('tar', ['czf', tar, '-C', dir, '.']);
  return tar;
}

async function startServer(dist) {
  const proc = spawn(skinmap, ['serve', '--data', data, '--port', '0', '--web', dist], { stdio: ['ignore', 'pipe', 'pipe'] });
  let err = '';
  proc.stderr.on('data', (d) => { err += d; });
  const url = await new Promise((resolve, reject) => {
    let out = '';
    proc.stdout.on('data', (d) => { out += d; const m = out.match(/https?:\/\/[^\s]+/); if (m) resolve(m[0].replace(/\/?$/, '/')); });
    proc.on('exit', (c) => reject(new Error(`skinmap serve exited with ${c}: ${err}`)));
    setTimeout(() => reject(new Error('skinmap serve printed no URL in 30 s')), 30000);
  });
  return { proc, url, stderr: () => err };
}

// Pixels of an element as displayed (a screenshot, also kept as an artifact): the fraction
// that differs from the dominant (background) colour and a 32x32 grey thumbnail to compare frames.
async function pixels(page, selector, name) {
  const png = await page.locator(selector).screenshot({ path: path.join(artifacts, `${name}.png`) });
  return page.evaluate(async (b64) => {
    const img = new Image(); img.src = `data:image/png;base64,${b64}`; await img.decode();
    const c = document.createElement('canvas'); c.width = img.width; c.height = img.height;
    const g = c.getContext('2d'); g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    // Background: the most common colour (quantised), so borders and focus rings do not count.
    const counts = new Map();
    for (let i = 0; i < d.length; i += 4) { const k = ((d[i] >> 4) << 8) | ((d[i + 1] >> 4) << 4) | (d[i + 2] >> 4); counts.set(k, (counts.get(k) || 0) + 1); }
    const bg = [...counts.entries()].sort((a, b) => b[1] - a[1])[0][0];
    let differ = 0;
    for (let i = 0; i < d.length; i += 4) if ((((d[i] >> 4) << 8) | ((d[i + 1] >> 4) << 4) | (d[i + 2] >> 4)) !== bg) differ++;
    const t = document.createElement('canvas'); t.width = 32; t.height = 32;
    const tg = t.getContext('2d'); tg.drawImage(img, 0, 0, 32, 32);
    const td = tg.getImageData(0, 0, 32, 32).data; const thumb = [];
    for (let i = 0; i < td.length; i += 4) thumb.push((td[i] + td[i + 1] + td[i + 2]) / 3);
    return { width: c.width, height: c.height, nonBlank: differ / (d.length / 4), thumb };
  }, png.toString('base64'));
}
const meanDiff = (a, b) => a.thumb.reduce((s, v, i) => s + Math.abs(v - b.thumb[i]), 0) / a.thumb.length;

// The second visit goes in through the API so its reconstruction runs while the browser
// looks at the first one.
async function apiUpload(url, token, visitId, file) {
  const bytes = fs.readFileSync(file);
  const auth = { Authorization: `Bearer ${token}` };
  const created = await (await fetch(`${url}api/v1/visits/${visitId}/uploads`, { method: 'POST', headers: { ...auth, 'Content-Type': 'application/json' },
    body: JSON.stringify({ size: bytes.length, sha256: createHash('sha256').update(bytes).digest('hex'), filename: path.basename(file), then_queue: 'reconstruct' }) })).json();
  const res = await fetch(`${url}api/v1/uploads/${created.id}`, { method: 'PUT', headers: { ...auth, 'Upload-Offset': '0', 'Content-Type': 'application/octet-stream' }, body: bytes });
  if (res.status !== 201) throw new Error(`API upload answered ${res.status}: ${await res.text()}`);
  return (await res.json()).job;
}

let server = null, browser = null, page = null;
try {
  const dist = path.join(work, 'dist');
  log('building the client and simulating two sessions');
  const [, good1, good2] = await Promise.all([
    run(path.join(webDir, 'node_modules', '.bin', 'vite'), ['build', '--outDir', dist, '--emptyOutDir', '--logLevel', 'warn'], { cwd: webDir }),
    makeBundle('visit1', 1), makeBundle('visit2', 2)]);
  const badDir = path.join(work, 'bad');
  fs.mkdirSync(path.join(badDir, 'camera'), { recursive: true });
  fs.writeFileSync(path.join(badDir, 'session.json'), '{"format_version": 1}');
  const bad = path.join(work, 'bad.tar.gz');
  await run('tar', ['czf', bad, '-C', badDir, '.']);
  const token = (await run(skinmap, ['clinic', 'add', 'Web test clinic', '--data', data])).stdout.trim();
  server = await startServer(dist);
  log(`server at ${server.url}`);

  browser = await chromium.launch({ executablePath: chromiumPath, headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update', '--disable-sync'] });
  const context = await browser.newContext({ viewport: { width: 1280, height: 900 }, acceptDownloads: true });
  page = await context.newPage();
  const consoleErrors = [];
  page.on('pageerror', (e) => consoleErrors.push(String(e)));
  // What arrives over the page's WebSockets, seen by the browser itself (not by the page's code).
  const wsFrames = { opened: [], byType: {} };
  page.on('websocket', (ws) => {
    wsFrames.opened.push(ws.url());
    ws.on('framereceived', (f) => {
      try { const t = JSON.parse(f.payload).type; wsFrames.byType[t] = (wsFrames.byType[t] || 0) + 1; } catch { /* not JSON */ }
    });
  });

  // Sign-in.
  await page.goto(server.url);
  await page.getByRole('heading', { name: 'Sign in' }).waitFor();
  await page.fill('#token', 'smk_' + '0'.repeat(64));
  await page.click('button[type=submit]');
  await page.getByText('That token is not valid for this server.').waitFor();
  check(true, 'a wrong token is refused in words');
  // The right one by keyboard alone: the field has focus when the page opens, Enter submits.
  await page.reload();
  await page.getByRole('heading', { name: 'Sign in' }).waitFor();
  check(await page.evaluate(() => document.activeElement && document.activeElement.id === 'token'), 'the token field has focus on the sign-in page');
  await page.keyboard.type(token);
  await page.keyboard.press('Enter');
  await page.getByRole('heading', { name: 'Patients' }).waitFor();
  check(await page.getByText('No patients yet').isVisible(), 'a fresh clinic shows an empty patient list');

  // Patient and visits.
  await page.fill('#new-patient', 'P-0001');
  await page.click('text=Add patient');
  await page.getByRole('heading', { name: 'Patient P-0001' }).waitFor();
  await page.fill('#visit-label', 'baseline');
  await page.click('text=Add visit');
  await page.getByRole('heading', { name: 'Visit 1 — baseline' }).waitFor();
  const visit1 = Number(page.url().match(/visits\/(\d+)/)[1]);

  // A rejected bundle shows the validator's problems next to the file.
  await page.setInputFiles('#bundle', bad);
  await page.click('text=Upload and reconstruct');
  await page.getByText('bad.tar.gz was rejected:').waitFor({ timeout: 30000 });
  const problems = await page.locator('ul.problems li').allTextContents();
  check(problems.length > 0, `rejected bundle lists ${problems.length} validator problem(s), first: "${problems[0]}"`);
  check((await page.textContent('#upload-percent')).startsWith('100 %'), 'the progress bar reached 100 % before validation');
  await page.screenshot({ path: path.join(artifacts, '01-upload-rejected.png'), fullPage: true });

  // The good bundle: its second chunk's connection drops once (the client asks the server
  // for the offset and resumes), then every PUT from 2 MiB on fails until the page is
  // reloaded, as if the laptop lost its network and the user reloaded; picking the same
  // file again must resume from what the server holds, not from 0.
  const MiB = 1 << 20;
  let dropped = 0, cut = 0, puts = 0, reloaded = false;
  const offsetsAfterReload = [];
  await page.route('**/api/v1/uploads/*', async (route) => {
    const req = route.request();
    if (req.method() !== 'PUT') return route.continue();
    puts++;
    const offset = Number(req.headers()['upload-offset']);
    if (reloaded) { offsetsAfterReload.push(offset); return route.continue(); }
    if (offset > 0 && dropped === 0) { dropped++; return route.abort('connectionreset'); }
    if (offset >= 2 * MiB) { cut++; return route.abort('connectionreset'); }
    return route.continue();
  });
  await page.setInputFiles('#bundle', good1);
  await page.click('text=Upload and reconstruct');
  for (const end = Date.now() + 60000; cut < 1; await page.waitForTimeout(100)) if (Date.now() > end) throw new Error('the upload never reached 2 MiB');
  const uploadId = Number(await page.evaluate(() => Object.entries(localStorage).find(([k]) => k.startsWith('skinmap.upload.'))[1]));
  const held = (await (await fetch(`${server.url}api/v1/uploads/${uploadId}`, { headers: { Authorization: `Bearer ${token}` } })).json()).offset;
  reloaded = true;
  await page.reload();
  await page.getByRole('heading', { name: 'Visit 1 — baseline' }).waitFor();
  await page.setInputFiles('#bundle', good1);
  await page.click('text=Upload and reconstruct');
  await page.waitForURL(/#\/jobs\/\d+$/, { timeout: 60000 });
  await page.unroute('**/api/v1/uploads/*');
  const job1 = Number(page.url().match(/jobs\/(\d+)/)[1]);
  check(job1 > 0 && dropped === 1, `upload of ${fs.statSync(good1).size} bytes in ${puts} PUTs survived a dropped chunk; reconstruction job #${job1} opened`);
  check(held >= 2 * MiB && offsetsAfterReload[0] === held && !offsetsAfterReload.includes(0),
    `after a page reload the upload resumed at byte ${offsetsAfterReload[0]} (the server held ${held}), PUTs after the reload at ${offsetsAfterReload.join(', ')}`);

  const seen = new Set();
  const deadline = Date.now() + 300000;
  for (;;) {
    const text = await page.textContent('#job-state');
    const stage = await page.textContent('#job-stage');
    if (stage) seen.add(stage.replace(/\s*\(\d+ of \d+\)/, ''));
    if (/succeeded|failed|cancelled/.test(text)) { check(/succeeded/.test(text), `job #${job1} finished: "${text}"`); break; }
    if (Date.now() > deadline) throw new Error(`job #${job1} did not finish in 300 s: ${text}`);
    await page.waitForTimeout(300);
  }
  check(seen.size >= 2, `the job page showed ${seen.size} progress stages live: ${[...seen].join(' | ')}`);
  const transport = await page.evaluate(() => ({ ...document.querySelector('#job-transport').dataset, text: document.querySelector('#job-transport').textContent }));
  check(transport.mode === 'websocket' && Number(transport.wsUpdates) >= 2 && Number(transport.polls) === 0,
    `the job page was fed over the WebSocket: "${transport.text}", ${transport.wsUpdates} WebSocket updates, ${transport.polls} polls`);
  check(wsFrames.opened.some((u) => /\/api\/v1\/ws\?ticket=smt_[0-9a-f]{64}$/.test(u)) && (wsFrames.byType['job.progress'] || 0) >= 1 && (wsFrames.byType['job.state'] || 0) >= 1,
    `the browser opened ${wsFrames.opened.length} WebSocket(s) with a ticket and received ${JSON.stringify(wsFrames.byType)}`);
  // Visit 2 through the API once visit 1 has its skin map, so its reconstruction also
  // relocalizes it in visit 1 (the server records the visit transform).
  const authJson = { Authorization: `Bearer ${token}`, 'Content-Type': 'application/json' };
  const { patient_id: patientId } = await (await fetch(`${server.url}api/v1/visits/${visit1}`, { headers: authJson })).json();
  const visit2 = await (await fetch(`${server.url}api/v1/patients/${patientId}/visits`, { method: 'POST', headers: authJson, body: JSON.stringify({ label: 'follow-up' }) })).json();
  const job2 = await apiUpload(server.url, token, visit2.id, good2);
  log(`visit 2 uploaded through the API, job #${job2.id}`);

  await page.screenshot({ path: path.join(artifacts, '02-job-succeeded.png'), fullPage: true });

  // 3D view.
  await page.click('text=3D view and quality report');
  await page.locator('#view3d-status[data-ready=true]').waitFor({ timeout: 180000 });
  log(await page.textContent('#view3d-status'));
  await page.waitForTimeout(1000);
  const v1 = await pixels(page, '#view3d', '03-view3d');
  check(v1.nonBlank > 0.02, `3D canvas is not blank (${(100 * v1.nonBlank).toFixed(1)} % of pixels differ from the background)`);
  const box = await page.locator('#view3d').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 150, box.y + box.height / 2 + 60, { steps: 8 });
  await page.mouse.up();
  await page.waitForTimeout(500);
  const v2 = await pixels(page, '#view3d', '04-view3d-rotated');
  check(meanDiff(v1, v2) > 1, `dragging rotates the scene (mean thumbnail change ${meanDiff(v1, v2).toFixed(2)} grey levels)`);
  await page.focus('#view3d');
  for (let i = 0; i < 8; i++) await page.keyboard.press('ArrowLeft');  // 4 moved a sparse scene by under 1 grey level once
  await page.waitForTimeout(300);
  const v3 = await pixels(page, '#view3d', '05-view3d-keyboard');
  check(meanDiff(v2, v3) > 1, `arrow keys orbit the camera (change ${meanDiff(v2, v3).toFixed(2)})`);
  const captions = await page.locator('figure.plot figcaption').allTextContents();
  check(captions.length === 3 && captions[0].startsWith('Inliers per frame'), `report plots: ${captions.join(', ')}`);
  await page.screenshot({ path: path.join(artifacts, '06-view3d-page.png'), fullPage: true });

  // Reslice view: first image, then the plane moves by keyboard and the image changes.
  await page.click('text=Reslice view');
  await page.locator('#reslice-canvas[data-generation]').waitFor({ timeout: 60000 });
  const r1 = await pixels(page, '#reslice-canvas', '07-reslice');
  check(r1.nonBlank > 0.02, `reslice is not blank (${(100 * r1.nonBlank).toFixed(1)} % of pixels differ from the background)`);
  const gen = async () => Number(await page.getAttribute('#reslice-canvas', 'data-generation'));
  const settle = async (after) => { await page.waitForFunction((g) => Number(document.querySelector('#reslice-canvas').dataset.generation) > g && !document.querySelector('#reslice-status').textContent.startsWith('Reslicing'), after, { timeout: 30000 }); };
  let g0 = await gen();
  await page.focus('#reslice-canvas');
  for (let i = 0; i < 6; i++) await page.keyboard.press('ArrowUp');
  await settle(g0);
  check((await page.textContent('#plane-readout')).startsWith('Offset 3.0 mm'), `six ArrowUp presses move the plane 3 mm: "${await page.textContent('#plane-readout')}"`);
  const r2 = await pixels(page, '#reslice-canvas', '08-reslice-moved');
  check(meanDiff(r1, r2) > 1, `moving the plane changes the reslice (change ${meanDiff(r1, r2).toFixed(2)})`);
  g0 = await gen();
  for (let i = 0; i < 5; i++) await page.keyboard.press('ArrowRight');
  await settle(g0);
  const r3 = await pixels(page, '#reslice-canvas', '09-reslice-tilted');
  check(meanDiff(r2, r3) > 1, `tilting the plane changes the reslice (change ${meanDiff(r2, r3).toFixed(2)}); ${await page.textContent('#reslice-status')}`);

  // Distance measurement: two clicks 100 image pixels apart.
  const info = await page.textContent('.controls');
  const pixelMm = Number(info.match(/image ([\d.]+) mm per pixel/)[1]);
  await page.click('#measure');
  const cb = await page.locator('#reslice-canvas').boundingBox();
  const scale = cb.width / 384;
  await page.mouse.click(cb.x + 100 * scale, cb.y + 150 * scale);
  await page.mouse.click(cb.x + 200 * scale, cb.y + 150 * scale);
  const measured = Number((await page.textContent('#reslice-status')).match(/Distance: ([\d.]+) mm/)[1]);
  check(Math.abs(measured - 100 * pixelMm) < 2 * pixelMm, `measured ${measured} mm for 100 px at ${pixelMm} mm/px`);

  // PNG export.
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#export-png')]);
  const exported = path.join(artifacts, '10-exported-reslice.png');
  await download.saveAs(exported);
  const head = fs.readFileSync(exported).subarray(0, 8).toString('hex');
  check(head === '89504e470d0a1a0a' && fs.statSync(exported).size > 1000, `exported ${download.suggestedFilename()} is a PNG of ${fs.statSync(exported).size} bytes`);

  // Tablet width: no horizontal scrolling, the reslice still shows.
  await page.setViewportSize({ width: 768, height: 1024 });
  await page.waitForTimeout(300);
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  check(overflow <= 1, `no horizontal overflow at 768 px wide (${overflow} px)`);
  await page.screenshot({ path: path.join(artifacts, '11-reslice-tablet.png'), fullPage: true });
  await page.setViewportSize({ width: 1280, height: 900 });

  // Visit comparison once job 2 is done.
  const auth = { headers: { Authorization: `Bearer ${token}` } };
  for (const end = Date.now() + 300000; ;) {
    const j = await (await fetch(`${server.url}api/v1/jobs/${job2.id}`, auth)).json();
    if (j.state === 'succeeded') break;
    if (j.state === 'failed' || j.state === 'cancelled' || Date.now() > end) throw new Error(`job #${job2.id}: ${j.state} ${j.error || ''}`);
    await page.waitForTimeout(1000);
  }
  await page.goto(`${server.url}#/patients/${visit2.patient_id}`);
  await page.click('text=Compare two visits');
  await page.locator('#compare-canvas-1[data-generation]').waitFor({ timeout: 60000 });
  await page.locator('#compare-canvas-0[data-generation]').waitFor({ timeout: 60000 });
  const c0 = await pixels(page, '#compare-canvas-0', '12-compare-visit1');
  const c1 = await pixels(page, '#compare-canvas-1', '13-compare-visit2');
  check(c0.nonBlank > 0.02 && c1.nonBlank > 0.02, `both visits show a reslice (${(100 * c0.nonBlank).toFixed(1)} %, ${(100 * c1.nonBlank).toFixed(1)} %)`);
  const names2 = (await (await fetch(`${server.url}api/v1/jobs/${job2.id}/artifacts`, auth)).json()).artifacts.map((a) => a.name);
  log(`job #${job2.id} artifacts: ${names2.join(', ')}`);
  const note = await page.textContent('#compare-note');
  const { visit_transforms: transforms } = await (await fetch(`${server.url}api/v1/patients/${visit2.patient_id}/skin-maps`, auth)).json();
  // Both simulated visits carry the scale marker, so visit 2 is relocalized in visit 1's
  // skin map and its volume is stored in visit 1's frame too: one plane through both.
  checkAndGoOn(transforms.length === 1 && names2.includes('first_visit_volume.mha') && note.startsWith("Visit 2's volume is shown in visit 1's frame"),
    `the comparison goes through the stored visit transform (${transforms.length} stored, residual ${transforms.length ? transforms[0].residual_mm.toFixed(2) : '-'} mm): "${note}"`);
  log(`visit 1 vs visit 2 on the shared plane: mean thumbnail difference ${meanDiff(c0, c1).toFixed(2)} grey levels`);
  const gens = async () => Promise.all([0, 1].map(async (i) => Number(await page.getAttribute(`#compare-canvas-${i}`, 'data-generation'))));
  const before = await gens();
  await page.focus('#compare-canvas-0');
  for (let i = 0; i < 4; i++) await page.keyboard.press('ArrowUp');
  await page.waitForFunction((b) => [0, 1].every((i) => Number(document.querySelector(`#compare-canvas-${i}`).dataset.generation) > b[i]), before, { timeout: 30000 });
  await page.waitForTimeout(500);
  const c1b = await pixels(page, '#compare-canvas-1', '14-compare-visit2-moved');
  check(meanDiff(c1, c1b) > 1, `moving the shared plane from visit 1 changes visit 2's reslice too (change ${meanDiff(c1, c1b).toFixed(2)})`);
  await page.screenshot({ path: path.join(artifacts, '15-compare.png'), fullPage: true });
  // Jobs: cancel and retry from the job page (a fresh job on visit 1's session).
  const extra = await (await fetch(`${server.url}api/v1/jobs`, { method: 'POST', headers: { ...auth.headers, 'Content-Type': 'application/json' },
    body: JSON.stringify({ session_id: (await (await fetch(`${server.url}api/v1/jobs/${job1}`, auth)).json()).session_id, kind: 'reconstruct' }) })).json();
  await page.goto(`${server.url}#/jobs/${extra.id}`);
  await page.click('#job-cancel');
  await page.locator('#job-state', { hasText: 'cancel' }).waitFor({ timeout: 60000 });
  await page.locator('#job-retry').waitFor({ timeout: 120000 });
  check(/cancelled/.test(await page.textContent('#job-state')), `cancel from the page: "${await page.textContent('#job-state')}"`);
  await page.click('#job-retry');
  await page.locator('#job-state', { hasText: /queued|running/ }).waitFor({ timeout: 30000 });
  check(true, `retry from the page: "${await page.textContent('#job-state')}"`);
  await page.screenshot({ path: path.join(artifacts, '16-job-retried.png'), fullPage: true });
  await page.click('#job-cancel');
  await page.locator('#job-retry').waitFor({ timeout: 120000 });
  // A job that fails for real: relocalizing the first visit, which has no earlier visit's map.
  const doomed = await (await fetch(`${server.url}api/v1/jobs`, { method: 'POST', headers: { ...auth.headers, 'Content-Type': 'application/json' },
    body: JSON.stringify({ session_id: (await (await fetch(`${server.url}api/v1/jobs/${job1}`, auth)).json()).session_id, kind: 'relocalize' }) })).json();
  await page.goto(`${server.url}#/jobs/${doomed.id}`);
  await page.locator('#job-error p.error').waitFor({ timeout: 120000 });
  const failedText = await page.textContent('#job-error');
  check(/failed/.test(await page.textContent('#job-state')) && /no earlier visit with a skin map/.test(failedText) && await page.locator('#job-retry').isVisible(),
    `a failed job shows its error in words: "${failedText}"`);
  await page.screenshot({ path: path.join(artifacts, '17-job-failed.png'), fullPage: true });
  check(consoleErrors.length === 0, `no uncaught page errors${consoleErrors.length ? `: ${consoleErrors.join('; ')}` : ''}`);
} catch (e) {
  if (!failed) failed++;
  log(`ERROR: ${e.stack || e}`);
  if (page) await page.screenshot({ path: path.join(artifacts, 'failure.png'), fullPage: true }).catch(() => {});
  if (server) log(`server stderr (tail): ${server.stderr().slice(-2000)}`);
} finally {
  if (server && process.env.SKINMAP_WEB_E2E_VERBOSE) log(`server stderr:\n${server.stderr()}`);
  if (browser) await browser.close().catch(() => {});
  if (server) { server.proc.kill('SIGTERM'); await new Promise((r) => { server.proc.on('exit', r); setTimeout(r, 10000); }); }
  fs.rmSync(work, { recursive: true, force: true });
  log(`screenshots in ${artifacts}`);
  console.log(`${passed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
}
