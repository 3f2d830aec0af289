// `tipiano annot serve` in Debian's Chromium, driven by keys only (run by tests/serve_cli.rs).
// Usage: node review_app.mjs TIPIANO DATASET CHROMIUM LOG.json [SCREENSHOT.png]
//
// Reviews the 20 most doubtful notes: changes 5, accepts 10, skips 2, marks 3 unsure (the first
// with a comment, typed after `c`); kills the
// server with SIGKILL after each of the first 10 decisions (checking with `annot status` that
// every decision made so far is on disk) and starts it again; undoes four decisions and makes
// them again; tries to post from another origin and without the token. Writes what it did and
// measured to LOG.json for the Rust test to check against the dataset; exits non-zero on any
// failed check.
import { chromium } from 'playwright-core';
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, writeFileSync } from 'node:fs';
import { delimiter, join } from 'node:path';

const [tipiano, dataset, browserName, logPath, screenshot] = process.argv.slice(2);
const fail = (why) => { console.error(`review_app: ${why}`); process.exit(1); };
// A bare name (`chromium`) as the shell would find it on PATH.
const browserPath = browserName.includes('/') ? browserName
  : (process.env.PATH || '').split(delimiter).map((d) => join(d, browserName)).find(existsSync) || fail(`no ${browserName} on PATH`);

let server = null;
function start() {
  return new Promise((resolve, reject) => {
    const child = spawn(tipiano, ['annot', 'serve', '--dataset', dataset, '--reviewer', 'ann', '--port', '0', '--max', '20'], { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '', err = '';
    child.stdout.on('data', (d) => {
      out += d;
      const m = /open (http:\/\/\S+)/.exec(out);
      if (m) resolve({ child, url: m[1] });
    });
    child.stderr.on('data', (d) => { err += d; });
    child.on('exit', (code) => reject(new Error(`the server exited (${code}): ${err}`)));
  });
}
function kill() {
  server.child.removeAllListeners('exit');
  server.child.kill('SIGKILL');
}
function status() {
  const r = spawnSync(tipiano, ['annot', 'status', '--dataset', dataset, '--json'], { encoding: 'utf8' });
  if (r.status !== 0) fail(`annot status: ${r.stderr}`);
  return JSON.parse(r.stdout).total;
}

const browser = await chromium.launch({ executablePath: browserPath, headless: true, args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'] });
const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
const state = () => page.evaluate(() => JSON.parse(document.getElementById('tipiano-review').textContent || '{}'));
async function settled() {
  await page.waitForFunction(() => {
    const s = JSON.parse(document.getElementById('tipiano-review').textContent || '{}');
    return s.ready && s.view_ready;
  }, null, { timeout: 30000 });
  return state();
}
async function open() {
  server = await start();
  const t0 = Date.now();
  await page.goto(server.url);
  await settled();
  return Date.now() - t0;
}
const queue = () => page.evaluate(() => fetch('/api/queue').then((r) => r.json()));

const opened_ms = [await open()];
const notes = (await queue()).notes;
if (notes.length !== 20) fail(`${notes.length} notes queued, not 20`);
// Which key for which of the 20 notes, in queue order (the app moves on to the next note left).
const plan = notes.map((n, k) => {
  if (k < 5) {
    const finger = (parseInt(n.proposed.slice(1), 10) % 5) + 1;
    return { key: String(finger), verdict: n.hand + finger, outcome: 'changed' };
  }
  if (k < 15) return { key: 'Enter', verdict: n.proposed, outcome: 'accepted' };
  if (k < 17) return { key: 'ArrowRight', verdict: null, outcome: null };
  return { key: '?', verdict: '?', outcome: 'unsure' };
});
let keypresses = 0;
const timings = [], writes = [], onDisk = [];
const COMMENT = "can't tell: thumb or 2?";
const press = async (key) => { keypresses += 1; await page.keyboard.press(key); };
let fingers = 0, unsure = 0;
for (const [k, step] of plan.entries()) {
  const before = await state();
  if (before.index !== k) fail(`note ${k}: the app shows note ${before.index}`);
  // The first unsure note says why: `c`, the words, Enter keep the comment for the decision.
  if (k === 17) {
    await press('c');
    await page.keyboard.type(COMMENT);
    await press('Enter');
  }
  await press(step.key);
  // The app has moved on once the decision is on disk.
  await page.waitForFunction((k) => {
    const s = JSON.parse(document.getElementById('tipiano-review').textContent || '{}');
    return s.ready && s.index !== k;
  }, k, { timeout: 30000 });
  const after = await state();
  if (step.outcome) {
    timings.push(after.timings_ms[after.timings_ms.length - 1]);
    writes.push(after.write_ms[after.write_ms.length - 1]);
    onDisk.push(after.on_disk_ms[after.on_disk_ms.length - 1]);
  }
  if (step.outcome === 'unsure') unsure += 1; else if (step.outcome) fingers += 1;
  if (k < 10) {
    kill();
    const s = status();
    if (s.reviewed.r1 !== fingers || s.unsure.r1 !== unsure) fail(`after the kill following note ${k}: status says ${JSON.stringify(s)}, ${fingers} fingers and ${unsure} unsure were made`);
    opened_ms.push(await open());
  }
}
const reviewed = status();
if (reviewed.reviewed.r1 !== 15 || reviewed.unsure.r1 !== 3) fail(`after the review: ${JSON.stringify(reviewed)}`);
const reviewKeys = keypresses;
if (screenshot) {
  await page.waitForTimeout(1000);
  await page.screenshot({ path: screenshot });
}

// Undo the last four (three unsure, one accepted), then decide them again.
for (let i = 0; i < 4; i++) {
  const undone = (await state()).undo;
  await press('z');
  await page.waitForFunction((n) => {
    const s = JSON.parse(document.getElementById('tipiano-review').textContent || '{}');
    return s.ready && s.undo === n - 1;
  }, undone, { timeout: 30000 });
}
const undoneStatus = status();
if (undoneStatus.reviewed.r1 !== 14 || undoneStatus.unsure.r1 !== 0) fail(`after four undos: ${JSON.stringify(undoneStatus)}`);
if ((await state()).index !== 14) fail(`the last undo shows note ${(await state()).index}, not 14`);
for (const [k, key] of [[14, 'Enter'], [15, 'ArrowRight'], [16, 'ArrowRight'], [17, '?'], [18, '?'], [19, '?']]) {
  const s = await state();
  if (s.index !== k) fail(`redo: the app shows note ${s.index}, not ${k}`);
  if (k === 17) {
    await press('c');
    await page.keyboard.type(COMMENT);
    await press('Enter');
  }
  await press(key);
  await page.waitForFunction((k) => {
    const s = JSON.parse(document.getElementById('tipiano-review').textContent || '{}');
    return s.ready && s.index !== k;
  }, k, { timeout: 30000 });
}
const final = status();
if (final.reviewed.r1 !== 15 || final.unsure.r1 !== 3) fail(`after redoing: ${JSON.stringify(final)}`);
// The status page lists the unsure note with its comment.
const statusPage = await page.evaluate(() => fetch('/status').then((r) => r.text()));
if (!statusPage.includes('thumb or 2?') || !statusPage.includes('unsure')) fail(`the status page lacks the comment: ${statusPage}`);

// Another origin cannot post decisions, with the token or without; nor can a request without it.
const token = await page.evaluate(() => JSON.parse(document.getElementById('config').textContent).token);
const body = JSON.stringify({ index: 18, verdict: 'ok' });
const post = (headers) => fetch(`${server.url}api/decide`, { method: 'POST', headers: { 'Content-Type': 'application/json', ...headers }, body }).then((r) => r.status);
const refused = {
  other_origin_with_token: await post({ Origin: 'http://evil.example', 'X-Tipiano-Token': token }),
  no_origin_with_token: await post({ 'X-Tipiano-Token': token }),
  own_origin_without_token: await post({ Origin: new URL(server.url).origin }),
};
for (const [how, code] of Object.entries(refused)) {
  if (code !== 403) fail(`a POST ${how} was answered ${code}`);
}
// And from a page of another origin in the same browser: a "simple" request, which the browser
// sends without asking the server first (its answer hidden from the page); the dataset below
// shows whether it was refused.
const other = await browser.newPage();
await other.goto('data:text/html,<p>another site</p>');
await other.evaluate(async ({ url, body, token }) => {
  await fetch(`${url}api/decide`, { method: 'POST', mode: 'no-cors', headers: { 'Content-Type': 'text/plain', 'X-Tipiano-Token': token }, body }).catch(() => {});
  await fetch(`${url}api/decide`, { method: 'POST', mode: 'no-cors', headers: { 'Content-Type': 'text/plain' }, body }).catch(() => {});
}, { url: server.url, body, token });
const unchanged = status();
if (JSON.stringify(unchanged) !== JSON.stringify(final)) fail(`a refused POST changed the dataset: ${JSON.stringify(unchanged)}`);
kill();
await browser.close();

writeFileSync(logPath, JSON.stringify({
  notes: notes.map((n, k) => ({ piece: n.piece, note: n.note, proposed: n.proposed, verdict: plan[k].verdict, outcome: plan[k].outcome })),
  review_keypresses: reviewKeys,
  comment: COMMENT,
  keypresses,
  // From the key to the decision on disk (the server's clock at its commit against the key's
  // time, one machine), to the page holding the server's answer, and the server's part (the
  // request read, the lock, the log, the table, the commit).
  key_to_disk_ms: onDisk,
  key_to_answer_ms: timings,
  server_write_ms: writes,
  opened_ms,
  refused,
}, null, 1));
