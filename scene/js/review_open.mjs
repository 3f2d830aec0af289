// How long `annot serve`'s page takes to open in Debian's Chromium, until its note and 3-D view
// are shown: six opens in one browser, each a new page. Prints the times (ms) as JSON.
// Usage: node review_open.mjs URL [CHROMIUM]   (run by bench/review_app_bench.sh)
import { chromium } from 'playwright-core';
const [url, browser = '/usr/bin/chromium'] = process.argv.slice(2);
const b = await chromium.launch({ executablePath: browser, args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'] });
const times = [];
for (let i = 0; i < 6; i++) {
  const p = await b.newPage({ viewport: { width: 1280, height: 720 } });
  const t0 = Date.now();
  await p.goto(url);
  await p.waitForFunction(() => { const s = JSON.parse(document.getElementById('tipiano-review').textContent || '{}'); return s.ready && s.view_ready; }, null, { timeout: 60000 });
  times.push(Date.now() - t0);
  await p.close();
}
console.log(JSON.stringify(times));
await b.close();
