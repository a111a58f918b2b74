// Browser test of `graspkit gui`, run by tests/gui.rs: Playwright's driver on
// Debian's headless Chromium against a running server.
//
//   node tests/gui/browser.mjs URL GRASPKIT_BIN OUT_DIR [--bench N] [--screenshot FILE] [--viewport WxH]
//     [--recording FILE [--config FILE]] [--scenario-url URL]
//
// Checks: the page loads with no console errors; "close all" on the default box
// gives contacts and "grasp" reports force closure; a synergy slider moves the hand
// and changes the quality read-out; the exported scenario, analysed by
// `graspkit analyze`, gives the page's numbers; the SVG/PNG export works; a bad
// upload shows the command line's error and the server keeps serving; an upload
// over the limit is refused; a recording opens and its timeline scrubs; the
// screenshot shows the hand; with `--scenario-url` (a server started with a
// `--scenario` whose synergies are a 2-column matrix), the page has one synergy
// slider per column, they move the hand, and the export gives the page's numbers.
// Prints one JSON line of results (and the timings of
// `--bench N` slider moves); exits 1 with the failed check's message.
import { chromium } from 'playwright-core';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';

const [url, bin, outDir, ...rest] = process.argv.slice(2);
if (!url || !bin || !outDir) {
  console.error('usage: browser.mjs URL GRASPKIT_BIN OUT_DIR [--bench N] [--screenshot FILE] [--recording FILE] [--viewport WxH]');
  process.exit(2);
}
const opt = (name) => { const i = rest.indexOf(name); return i >= 0 ? rest[i + 1] : undefined; };
const benchN = Number(opt('--bench') || 0);
const screenshotPath = opt('--screenshot') || path.join(outDir, 'gui.png');
const recordingPath = opt('--recording');
const [viewWidth, viewHeight] = (opt('--viewport') || '1280x800').split('x').map(Number);
const scenarioUrl = opt('--scenario-url');
fs.mkdirSync(outDir, { recursive: true });

const results = {};
const step = async (name, f) => {
  const t0 = Date.now();
  try {
    await f();
  } catch (e) {
    e.message = `${name}: ${e.message}`;
    throw e;
  }
  results[name] = `ok ${Date.now() - t0} ms`;
};

const browser = await chromium.launch({
  executablePath: '/usr/bin/chromium',
  headless: true,
  args: [
    '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
  ],
  timeout: 60_000,
});
let failed = null;
try {
  const context = await browser.newContext({ viewport: { width: viewWidth, height: viewHeight }, acceptDownloads: true });
  const page = await context.newPage();
  page.setDefaultTimeout(30_000);
  const consoleErrors = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(String(e)));
  const gk = (expr) => page.evaluate(expr);
  const updates = () => gk('window.graspkit.updates');
  const waitUpdate = async (before) => {
    await page.waitForFunction((n) => window.graspkit.updates > n && !document.querySelector('#error:not([hidden])'), before);
  };

  await step('loads without console errors', async () => {
    await page.goto(url);
    await page.waitForFunction(() => window.graspkit && window.graspkit.ready);
    const gl = await gk(() => { const c = document.querySelector('canvas'); const g = c.getContext('webgl2') || c.getContext('webgl'); return !!g; });
    assert.ok(gl, 'no WebGL context');
    assert.deepEqual(consoleErrors, [], 'console errors');
    assert.equal(await page.isVisible('#error'), false, `error shown: ${await page.textContent('#error')}`);
  });

  await step('views', async () => {
    for (const v of ['front', 'top', 'side', 'iso']) await page.click(`#views button[data-view=${v}]`);
  });

  await step('close all on a box gives contacts and force closure', async () => {
    assert.equal(await gk('window.graspkit.state.object.shape'), 'box');
    let n = await updates();
    await page.click('#close-all');
    await waitUpdate(n);
    const live = await gk('window.graspkit.last.live_contacts.length');
    assert.ok(live >= 3, `${live} contacts after close all`);
    n = await updates();
    await page.click('#grasp');
    await waitUpdate(n);
    const a = await gk('window.graspkit.last.analysis');
    assert.ok(a && !a.error, `analysis: ${a && a.error}`);
    assert.equal(a.force_closure, true, 'no force closure');
    assert.match(await page.textContent('#analysis-summary'), /force closure: yes/);
    results.contacts = live;
  });

  await step('a synergy slider moves the hand and changes the quality read-out', async () => {
    const before = await gk(() => ({ tips: window.graspkit.last.hand.fingertips, value: document.querySelector('#metric-value').dataset.value }));
    const n = await updates();
    await page.evaluate(() => {
      const r = document.querySelector('#syn-0');
      r.value = String(Number(r.value) + 0.4);
      r.dispatchEvent(new Event('input'));
    });
    await waitUpdate(n);
    const after = await gk(() => ({ tips: window.graspkit.last.hand.fingertips, value: document.querySelector('#metric-value').dataset.value }));
    const moved = Math.max(...before.tips.map((p, i) => Math.hypot(...p.map((x, k) => x - after.tips[i][k]))));
    assert.ok(moved > 0.5, `fingertips moved by ${moved}`);
    assert.notEqual(after.value, before.value, 'the quality read-out did not change');
    assert.ok(Number.isFinite(Number(after.value)), `read-out ${after.value}`);
  });

  await step('the metric drop-down lists every quality index', async () => {
    const options = await page.$$eval('#metric option', (o) => o.map((x) => x.value));
    assert.deepEqual(options, ['min_singular_value', 'isotropy', 'ellipsoid_volume', 'dist_singular', 'uniformity', 'epsilon', 'force_margin']);
    for (const m of options) {
      await page.selectOption('#metric', m);
      const shown = await page.$eval('#metric-value', (e) => e.dataset.value);
      const value = await page.evaluate((k) => window.graspkit.last.analysis.metrics[k], m);
      assert.equal(shown, value === null ? '' : String(value), m);
    }
    await page.selectOption('#metric', 'isotropy');
  });

  await step('the exported scenario analysed by the CLI gives the page numbers', async () => {
    const [download] = await Promise.all([page.waitForEvent('download'), page.click('#export-scenario')]);
    const file = path.join(outDir, 'grasp.json');
    await download.saveAs(file);
    const cli = JSON.parse(execFileSync(bin, ['analyze', file], { encoding: 'utf8' }));
    const a = await gk('window.graspkit.last.analysis');
    assert.deepEqual(cli.quality, a.quality, 'quality');
    assert.deepEqual(cli.ferrari_canny, a.ferrari_canny, 'ferrari_canny');
    assert.equal(cli.internal_forces_dim, a.internal_forces_dim);
    assert.equal(cli.rb_dim, a.rb_dim);
    assert.deepEqual(cli.G, a.G, 'G');
    const shown = await page.$eval('#metric-value', (e) => e.dataset.value);
    assert.equal(shown, String(cli.quality.isotropy_index), 'isotropy shown');
    const opt = JSON.parse(execFileSync(bin, ['optimize', file], { encoding: 'utf8' }));
    assert.equal(opt.friction_margin, a.forces.friction_margin, 'friction margin');
  });

  await step('figure export (SVG, PNG)', async () => {
    for (const [id, head] of [['#export-svg', '<svg'], ['#export-png', '\x89PNG']]) {
      const [download] = await Promise.all([page.waitForEvent('download'), page.click(id)]);
      const file = path.join(outDir, await download.suggestedFilename());
      await download.saveAs(file);
      const text = fs.readFileSync(file).subarray(0, 200).toString('latin1');
      assert.ok(text.includes(head), `${id}: ${text.slice(0, 40)}`);
    }
  });

  await step('screenshot shows the hand', async () => {
    await page.click('#views button[data-view=iso]');
    const counts = await gk(() => {
      const c = document.querySelector('#canvas-holder canvas');
      const t = document.createElement('canvas'); t.width = c.width; t.height = c.height;
      const g = t.getContext('2d'); g.drawImage(c, 0, 0);
      const d = g.getImageData(0, 0, t.width, t.height).data;
      let drawn = 0; let bluish = 0;
      for (let i = 0; i < d.length; i += 4) {
        const [r, gg, b] = [d[i], d[i + 1], d[i + 2]];
        if (Math.abs(r - 0xf7) + Math.abs(gg - 0xf8) + Math.abs(b - 0xfa) > 40) drawn++;
        if (b > r + 25 && b > 60) bluish++;
      }
      return { drawn, bluish, total: d.length / 4 };
    });
    assert.ok(counts.drawn > 0.02 * counts.total, `only ${counts.drawn} of ${counts.total} pixels drawn`);
    assert.ok(counts.bluish > 0.005 * counts.total, `only ${counts.bluish} hand-coloured pixels`);
    await page.screenshot({ path: screenshotPath });
    results.screenshot = { file: screenshotPath, ...counts };
  });

  if (benchN > 0) {
    await step('bench', async () => {
      // The paradigmatic hand from its start posture closed on the box moved 15 mm
      // toward the fingertips: a 5-contact grasp.
      await page.evaluate(() => {
        const g = window.graspkit;
        g.state.q0 = g.info.state.q0.slice();
        g.state.z = g.state.z.map(() => 0);
        g.state.grasp = [];
        g.state.object.pose.position[1] = g.info.state.object.pose.position[1] + 15;
      });
      let n = await updates();
      await page.click('#close-all');
      await waitUpdate(n);
      n = await updates();
      await page.click('#grasp');
      await waitUpdate(n);
      results.bench_contacts = await gk('window.graspkit.state.grasp.length');
      results.bench_force_closure = await gk('window.graspkit.last.analysis.force_closure');
      results.timings_ms = await page.evaluate((k) => window.graspkit.benchmark(k, 0), benchN);
      results.renderer = await gk('window.graspkit.renderer');
      results.drawn = await gk('window.graspkit.drawn');
    });
  }

  await step('a bad upload shows the CLI error and the server keeps serving', async () => {
    const bad = 'name: bad\nfingers: [ {name: f, base: 3 }\n';
    const dir = fs.mkdtempSync(path.join(outDir, 'bad-'));
    fs.writeFileSync(path.join(dir, 'bad_hand.yaml'), bad);
    let cliMessage = '';
    try {
      execFileSync(bin, ['plan', '--hand', 'bad_hand.yaml', '--object', 'sphere:20', '--samples', '1'], { cwd: dir, encoding: 'utf8', stdio: 'pipe' });
    } catch (e) { cliMessage = String(e.stderr).trim().replace(/^graspkit: error: /, ''); }
    assert.ok(cliMessage.startsWith('bad_hand.yaml'), `CLI: ${cliMessage}`);
    await page.setInputFiles('#hand-upload', { name: 'bad_hand.yaml', mimeType: 'text/yaml', buffer: Buffer.from(bad) });
    await page.waitForSelector('#error:not([hidden])');
    const shown = (await page.textContent('#error')).trim();
    assert.equal(shown, cliMessage, 'the page error is not the CLI error');
    const big = await page.evaluate(async () => {
      const r = await fetch('/api/upload/object?name=big.stl', { method: 'POST', body: new Uint8Array(16 * 1024 * 1024 + 1) });
      return { status: r.status, body: await r.json() };
    });
    assert.equal(big.status, 413);
    assert.match(big.body.error, /larger than the limit of 16 MiB/);
    await page.setInputFiles('#object-upload', { name: 'broken.obj', mimeType: 'text/plain', buffer: Buffer.from('v 0 0 0\nf 1 2 3\n') });
    await page.waitForFunction(() => /broken\.obj/.test(document.querySelector('#error').textContent));
    // The server still answers: a slider move gives a fresh analysis.
    const n = await updates();
    await page.evaluate(() => { const r = document.querySelector('#syn-0'); r.value = String(Number(r.value) - 0.1); r.dispatchEvent(new Event('input')); });
    await waitUpdate(n);
    assert.equal(await page.isVisible('#error'), false);
    assert.ok(await gk('!!window.graspkit.last.analysis.metrics'));
  });

  if (recordingPath) {
    await step('a recording opens and its timeline scrubs', async () => {
      const config = opt('--config');
      if (config) {
        await page.setInputFiles('#recording-config', config);
        await page.waitForFunction(() => /config /.test(document.querySelector('#recording-config-info').textContent));
      }
      await page.setInputFiles('#recording-upload', recordingPath);
      await page.waitForFunction(() => window.graspkit.frame && window.graspkit.recording);
      const frames = await gk('window.graspkit.recording.frames');
      assert.ok(frames > 100, `${frames} frames`);
      const scrub = async (k) => {
        await page.evaluate((i) => { const t = document.querySelector('#timeline'); t.value = String(i); t.dispatchEvent(new Event('input')); }, k);
        await page.waitForFunction((i) => window.graspkit.frame.index === i, k);
        return gk('window.graspkit.frame');
      };
      // A quarter of the way the hand is still opened along synergy 1; at the end
      // it holds the tripod posture.
      const first = await scrub(Math.floor(frames / 4));
      const last = await scrub(frames - 1);
      assert.equal(last.status, 'OK');
      assert.equal(last.contacts.length, 3);
      assert.ok(Number.isFinite(last.quality.isotropy_index));
      const moved = Math.max(...first.hand.fingertips.map((p, i) => Math.hypot(...p.map((x, k) => x - last.hand.fingertips[i][k]))));
      assert.ok(moved > 1e-3, `the hand did not follow the recording (${moved} m)`);
      assert.match(await page.textContent('#recording-info'), /frame \d+\/\d+/);
      results.recording_frames = frames;
    });
  }

  if (scenarioUrl) {
    await step('a scenario synergy matrix gives one slider per column, moving the hand', async () => {
      const p = await context.newPage();
      p.setDefaultTimeout(30_000);
      p.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
      p.on('pageerror', (e) => consoleErrors.push(String(e)));
      await p.goto(scenarioUrl);
      await p.waitForFunction(() => window.graspkit && window.graspkit.ready);
      assert.equal(await p.isVisible('#error'), false, `error shown: ${await p.textContent('#error')}`);
      assert.equal(await p.evaluate(() => window.graspkit.state.synergy_matrix[0].length), 2);
      assert.equal(await p.$$eval('#synergy-sliders input[type=range]', (r) => r.length), 2);
      assert.equal(await p.inputValue('#synergy-count'), '2');
      assert.match(await p.textContent('#synergy-count-label'), /scenario synergies/);
      const sample = () => p.evaluate(() => ({ tips: window.graspkit.last.hand.fingertips, value: document.querySelector('#metric-value').dataset.value }));
      for (const id of ['#syn-0', '#syn-1']) {
        const before = await sample();
        const n = await p.evaluate(() => window.graspkit.updates);
        await p.evaluate((sel) => {
          const r = document.querySelector(sel);
          r.value = String(Number(r.value) + 0.4);
          r.dispatchEvent(new Event('input'));
        }, id);
        await p.waitForFunction((k) => window.graspkit.updates > k && !document.querySelector('#error:not([hidden])'), n);
        const after = await sample();
        const moved = Math.max(...before.tips.map((q, i) => Math.hypot(...q.map((x, k) => x - after.tips[i][k]))));
        assert.ok(moved > 0.5, `${id}: fingertips moved by ${moved}`);
        assert.notEqual(after.value, before.value, `${id}: the quality read-out did not change`);
      }
      const a = await p.evaluate(() => window.graspkit.last.analysis);
      assert.ok(a && !a.error, `analysis: ${a && a.error}`);
      const [download] = await Promise.all([p.waitForEvent('download'), p.click('#export-scenario')]);
      const file = path.join(outDir, 'scenario-synergies.json');
      await download.saveAs(file);
      assert.equal(JSON.parse(fs.readFileSync(file, 'utf8')).synergies.matrix[0].length, 2);
      const cli = JSON.parse(execFileSync(bin, ['analyze', file], { encoding: 'utf8' }));
      assert.deepEqual(cli.quality, a.quality, 'quality');
      assert.deepEqual(cli.G, a.G, 'G');
      // Another hand, then the scenario's again: the scenario's state comes back.
      const start = await p.evaluate(() => window.graspkit.scenarioStart);
      for (const key of ['paradigmatic', 'scenario']) {
        const n = await p.evaluate(() => window.graspkit.updates);
        await p.selectOption('#hand-select', key);
        await p.waitForFunction((k) => window.graspkit.updates > k, n);
      }
      assert.deepEqual(await p.evaluate(() => window.graspkit.state.grasp), start.grasp, 'the scenario grasp after re-selection');
      assert.deepEqual(await p.evaluate(() => window.graspkit.state.synergy_matrix), start.synergy_matrix, 'the scenario synergies after re-selection');
      assert.equal(await p.$$eval('#synergy-sliders input[type=range]', (r) => r.length), 2);
      await p.close();
    });
  }

  assert.deepEqual(consoleErrors.filter((e) => !/status of 4\d\d/.test(e)), [], 'console errors');
} catch (e) {
  failed = e;
} finally {
  await browser.close();
}
console.log(JSON.stringify(results));
if (failed) {
  console.error(`browser test failed: ${failed.message}`);
  process.exit(1);
}
