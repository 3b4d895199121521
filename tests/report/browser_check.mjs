// Opens a manitrack report in headless Chromium through the DevTools protocol (over a
// pipe; nothing downloaded) and checks what a person would see:
//   * no console errors, no uncaught exceptions, no network request (everything inlined);
//   * the skeleton canvas is not blank (pixel statistics of a screenshot of it);
//   * scrubbing the slider to frame k shows frame k's estimated activity (--expect k=name);
//   * playback of --bench frames: animation-frame intervals and drawing time per frame.
// Keeps the screenshots and a results JSON in --artefacts. Exit 0 = every check held.
// Usage: node browser_check.mjs --chromium /usr/bin/chromium
//          --report report.html --artefacts DIR [--expect 12=walk]... [--bench 1500] [--truth yes]
//          [--figures DIR]   (PNGs of the report's parts, seeking to the second --expect frame)
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';

const args = { expect: [] };
for (let i = 2; i < process.argv.length; i += 2) {
  const key = process.argv[i].replace(/^--/, ''), value = process.argv[i + 1];
  if (key === 'expect') args.expect.push(value); else args[key] = value;
}
for (const k of ['chromium', 'report', 'artefacts']) {
  if (!args[k]) { console.error(`browser_check: --${k} is required`); process.exit(2); }
}
fs.mkdirSync(args.artefacts, { recursive: true });
const failures = [];
function check(ok, what) { console.log((ok ? 'ok   ' : 'FAIL ') + what); if (!ok) failures.push(what); }

// PNG (8-bit RGB or RGBA, non-interlaced, as Chromium writes) -> {width, height, channels, pixels}.
function decodePng(buf) {
  let pos = 8, width = 0, height = 0, type = 0;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos), name = buf.toString('ascii', pos + 4, pos + 8), body = buf.subarray(pos + 8, pos + 8 + len);
    if (name === 'IHDR') {
      width = body.readUInt32BE(0); height = body.readUInt32BE(4); type = body[9];
      if (body[8] !== 8 || (type !== 2 && type !== 6) || body[12] !== 0) throw new Error('unsupported PNG layout');
    } else if (name === 'IDAT') idat.push(body);
    pos += 12 + len;
  }
  const raw = zlib.inflateSync(Buffer.concat(idat)), bpp = type === 6 ? 4 : 3, stride = width * bpp;
  const out = Buffer.alloc(height * stride);
  for (let y = 0; y < height; y++) {
    const filter = raw[y * (stride + 1)], src = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? out[y * stride + x - bpp] : 0, b = y > 0 ? out[(y - 1) * stride + x] : 0;
      const c = x >= bpp && y > 0 ? out[(y - 1) * stride + x - bpp] : 0;
      let v = src[x];
      if (filter === 1) v += a; else if (filter === 2) v += b; else if (filter === 3) v += (a + b) >> 1;
      else if (filter === 4) { const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c); v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c; }
      out[y * stride + x] = v & 255;
    }
  }
  return { width, height, channels: bpp, pixels: out };
}

const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'manitrack-chromium-'));
// The DevTools protocol over a pipe (fd 3 in, fd 4 out; NUL-terminated JSON messages): no
// port, no WebSocket, any Node version.
const browser = spawn(args.chromium, ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync', '--disable-extensions',
  `--user-data-dir=${profile}`, '--remote-debugging-pipe', '--window-size=1280,1800', 'about:blank'],
{ stdio: ['ignore', 'ignore', 'pipe', 'pipe', 'pipe'] });
let stderrText = '';
browser.stderr.on('data', (chunk) => { stderrText += chunk.toString(); });
browser.on('exit', (code) => {
  if (!finished) { console.error(`browser_check: chromium exited (${code}) early:\n${stderrText}`); finish(3); }
});
let finished = false;
const timer = setTimeout(() => { console.error('browser_check: timed out after 300 s'); finish(3); }, 300000);
function finish(code) {
  finished = true;
  clearTimeout(timer);
  try { browser.kill('SIGTERM'); } catch (e) { /* already gone */ }
  setTimeout(() => { fs.rmSync(profile, { recursive: true, force: true }); process.exit(code); }, 300);
}
const toBrowser = browser.stdio[3], fromBrowser = browser.stdio[4];
let nextId = 1, inbox = '';
const pending = new Map(), listeners = [];
fromBrowser.on('data', (chunk) => {
  inbox += chunk.toString();
  for (let end = inbox.indexOf('\0'); end >= 0; end = inbox.indexOf('\0')) {
    const msg = JSON.parse(inbox.slice(0, end));
    inbox = inbox.slice(end + 1);
    if (msg.id && pending.has(msg.id)) {
      const { resolve, reject } = pending.get(msg.id);
      pending.delete(msg.id);
      if (msg.error) reject(new Error(JSON.stringify(msg.error))); else resolve(msg.result);
    } else if (msg.method) {
      for (const l of listeners) l(msg);
    }
  }
});
function send(method, params = {}, sessionId) {
  const id = nextId++;
  toBrowser.write(JSON.stringify({ id, method, params, sessionId }) + '\0');
  return new Promise((resolve, reject) => pending.set(id, { resolve, reject }));
}

const { targetId } = await send('Target.createTarget', { url: 'about:blank' });
const { sessionId } = await send('Target.attachToTarget', { targetId, flatten: true });
const page = (method, params) => send(method, params, sessionId);
const problems = [], requests = [];
let loaded = null;
const loadedPromise = new Promise((resolve) => { loaded = resolve; });
listeners.push((msg) => {
  if (msg.sessionId !== sessionId) return;
  const p = msg.params;
  if (msg.method === 'Runtime.exceptionThrown') problems.push('exception: ' + (p.exceptionDetails.exception?.description || p.exceptionDetails.text));
  if (msg.method === 'Runtime.consoleAPICalled' && (p.type === 'error' || p.type === 'assert' || p.type === 'warning'))
    problems.push(`console.${p.type}: ` + p.args.map((a) => a.value ?? a.description).join(' '));
  if (msg.method === 'Log.entryAdded' && p.entry.level === 'error') problems.push('log: ' + p.entry.text);
  if (msg.method === 'Network.requestWillBeSent' && !/^(file|data|about):/.test(p.request.url)) requests.push(p.request.url);
  if (msg.method === 'Page.loadEventFired') loaded();
});
for (const domain of ['Runtime', 'Log', 'Page', 'Network']) await page(`${domain}.enable`);
const reportPath = path.resolve(args.report);
const t0 = Date.now();
await page('Page.navigate', { url: 'file://' + reportPath });
await loadedPromise;
const loadMs = Date.now() - t0;
async function evaluate(expression, awaitPromise = false) {
  const r = await page('Runtime.evaluate', { expression, awaitPromise, returnByValue: true });
  if (r.exceptionDetails) throw new Error(`${expression}: ${r.exceptionDetails.exception?.description || r.exceptionDetails.text}`);
  return r.result.value;
}
const results = { report: reportPath, bytes: fs.statSync(reportPath).size, load_ms: loadMs };
try {
  const frames = await evaluate('window.manitrackReport ? window.manitrackReport.frames : -1');
  results.frames = frames;
  check(frames > 0, `the report's script ran (manitrackReport.frames = ${frames})`);

  for (const e of args.expect) {
    const [k, name] = [parseInt(e.split('=')[0], 10), e.slice(e.indexOf('=') + 1)];
    // As a person scrubs: the slider's value changes and it fires 'input'.
    const shown = await evaluate(`(function(){const s=document.getElementById('scrub'); s.value=${k}; s.dispatchEvent(new Event('input')); return [document.getElementById('current-activity').textContent, s.value, manitrackReport.frame()];})()`);
    check(shown[0] === name && Number(shown[1]) === k && shown[2] === k,
      `scrubbing to frame ${k} shows activity '${shown[0]}' (expected '${name}'), scrub at ${shown[1]}`);
  }

  // Screenshot of the skeleton canvas at the first expected frame (or 0), the two skeletons
  // side by side (they overlap where the estimate is good): not blank, both colours there.
  const first = args.expect.length ? parseInt(args.expect[0], 10) : 0;
  const rect = await evaluate(`document.getElementById('side-by-side').click(); manitrackReport.seek(${first}); (function(){const r=document.getElementById('skeleton').getBoundingClientRect(); return [r.x + window.scrollX, r.y + window.scrollY, r.width, r.height];})()`);
  const shot = await page('Page.captureScreenshot', { format: 'png', clip: { x: rect[0], y: rect[1], width: rect[2], height: rect[3], scale: 1 } });
  const png = Buffer.from(shot.data, 'base64');
  fs.writeFileSync(path.join(args.artefacts, 'skeleton.png'), png);
  const img = decodePng(png);
  let nonWhite = 0, blue = 0, orange = 0;
  for (let i = 0; i < img.width * img.height; i++) {
    const r = img.pixels[i * img.channels], g = img.pixels[i * img.channels + 1], b = img.pixels[i * img.channels + 2];
    if (r < 235 || g < 235 || b < 235) nonWhite++;
    if (b > 150 && r < 80 && g > 90 && g < 150) blue++;       // estimate #1f77b4
    if (r > 200 && g > 60 && g < 120 && b < 80) orange++;     // truth #e4572e
  }
  results.skeleton_pixels = { width: img.width, height: img.height, non_white: nonWhite, estimate: blue, truth: orange };
  check(img.width > 100 && nonWhite > 0.005 * img.width * img.height,
    `skeleton canvas not blank: ${nonWhite} of ${img.width * img.height} pixels drawn`);
  check(blue > 200, `estimated skeleton visible: ${blue} pixels of its colour`);
  if (args.truth === 'yes') check(orange > 200, `true skeleton visible: ${orange} pixels of its colour`);
  await evaluate(`document.getElementById('side-by-side').click(); manitrackReport.seek(${first}); true`);
  const full = await page('Page.captureScreenshot', { format: 'png', captureBeyondViewport: true });
  fs.writeFileSync(path.join(args.artefacts, 'report.png'), Buffer.from(full.data, 'base64'));

  // --figures DIR: PNGs of the report's parts for the docs (scripts/figures.sh).
  if (args.figures) {
    fs.mkdirSync(args.figures, { recursive: true });
    const at = args.expect.length > 1 ? parseInt(args.expect[1], 10) : first;
    const parts = [['report-playback.png', '.row'], ['report-timeline.png', '#timeline-box'], ['report-errors.png', '#errors'], ['particle-mass.png', '#mass'],
      ['manifolds.png', '.manifolds'], ['evaluation-bars.png', '#evaluation-bars'], ['confusion.png', '#confusion']];
    for (const [name, selector] of parts) {
      const r = await evaluate(`manitrackReport.seek(${at}); (function(){const e=document.querySelector('${selector}'); if (!e) return null; const r=e.getBoundingClientRect(); return [r.x + window.scrollX, r.y + window.scrollY, r.width, r.height];})()`);
      if (!r) { console.log(`figure ${name}: no '${selector}' in this report, skipped`); continue; }
      const shot = await page('Page.captureScreenshot', { format: 'png', captureBeyondViewport: true, clip: { x: r[0], y: r[1], width: r[2], height: r[3], scale: 1 } });
      fs.writeFileSync(path.join(args.figures, name), Buffer.from(shot.data, 'base64'));
      console.log(`figure ${path.join(args.figures, name)} (frame ${at})`);
    }
  }

  if (args.bench) {
    const n = parseInt(args.bench, 10);
    results.playback = await evaluate(`manitrackReport.benchmark(${n})`, true);
    const p = results.playback;
    console.log(`playback of ${p.frames} frames: ${p.fps ? p.fps.toFixed(1) : '?'} frames/s; interval p50 ${p.interval_p50_ms?.toFixed(1)} ms, ` +
      `p95 ${p.interval_p95_ms?.toFixed(1)} ms, max ${p.interval_max_ms?.toFixed(1)} ms; drawing p50 ${p.draw_p50_ms?.toFixed(2)} ms, ` +
      `p95 ${p.draw_p95_ms?.toFixed(2)} ms, max ${p.draw_max_ms?.toFixed(2)} ms`);
    check(p.frames === Math.min(n, frames) && p.last_frame === p.frames - 1, `playback went through ${p.frames} frames to frame ${p.last_frame}`);
  }
} catch (e) {
  check(false, 'the page could be driven: ' + e.message);
}
results.problems = problems;
results.network_requests = requests;
check(problems.length === 0, `no console errors or exceptions${problems.length ? ': ' + problems.join(' | ') : ''}`);
check(requests.length === 0, `no network requests${requests.length ? ': ' + requests.join(' ') : ''}`);
results.failures = failures;
fs.writeFileSync(path.join(args.artefacts, 'results.json'), JSON.stringify(results, null, 2));
console.log(`artefacts: ${args.artefacts} (skeleton.png, report.png, results.json)`);
finish(failures.length ? 1 : 0);
