// Drives the dashboard in Debian's headless chromium, as a person at the bench would: waits
// for the live view, triggers a drop, reads its impact speed, records and stops. Writes
// screenshots (the page, each receiver's I/Q canvas) to OUT and prints what it saw as JSON.
// usage: node dashboard.js URL OUT NODE_MODULES_DIR
"use strict";
const fs = require("fs");
const path = require("path");
const [url, out, modules] = process.argv.slice(2);
const { chromium } = require(path.resolve(modules, "playwright-core"));
const errors = [];  // what the page logged as errors

const text = (page, id) => page.textContent("#" + id);
const waitText = (page, id, re, timeout) =>
  page.waitForFunction(([i, s]) => new RegExp(s).test(document.getElementById(i).textContent), [id, re.source], { timeout });
// A step that has not happened in `ms` fails naming itself, rather than at the script's timeout.
const within = (what, ms, promise) => Promise.race([promise, new Promise((_, reject) =>
  setTimeout(() => reject(new Error(`${what}: not within ${ms / 1000} s`)), ms).unref())]);

(async () => {
  const context = await chromium.launchPersistentContext(fs.mkdtempSync(path.join(out, "profile-")), {
    executablePath: "/usr/bin/chromium",
    headless: true,
    viewport: { width: 1300, height: 1000 },
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  try {
    const page = context.pages()[0] || (await context.newPage());
    page.on("pageerror", (e) => errors.push(e.message));
    page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    await page.goto(url);
    await page.waitForFunction(() => Number(document.body.dataset.ticks || 0) > 5, null, { timeout: 15000 });
    const address = page.url();  // the token given in the address must be gone from it (history)
    await waitText(page, "state", /at rest/, 15000);  // the trigger has learned the noise: armed
    // In the page: the canvases as drawn from the first snapshot that meets a condition (a
    // screenshot round trip could miss the 0.1 s of fast fall).
    await page.evaluate(() => {
      window.canvasesWhen = (met) => new Promise((resolve) => {
        const draw = window.show;
        window.show = (s) => {
          draw(s);
          if (!met(s)) return;
          window.show = draw;
          resolve(Array.from(document.querySelectorAll("canvas.iq"), (c) => c.toDataURL("image/png")));
        };
      });
    });
    const save = (name, urls) => urls.forEach((u, k) =>
      fs.writeFileSync(path.join(out, `${name}-${k}.png`), Buffer.from(u.split(",")[1], "base64")));
    // Mid-fall, tracked at more than 1 m/s, the I/Q points run round several turns in the
    // trail's 0.1 s (the path grows at ~2 m/s, 60 wavelengths a second).
    const midFall = page.evaluate(() => canvasesWhen((s) => s.tracker.state === "tracking" && s.tracker.have_position && s.tracker.speed_mps > 1));
    await page.click("#trigger");
    save("live", await within("a snapshot mid-fall, tracked above 1 m/s", 20000, midFall));
    // The fitted ellipse once the trail's 0.1 s holds only the sphere at rest: 0.15 s of
    // samples after the first snapshot that shows the impact. Earlier, the fall's last turns
    // are still in the trail, drawn over the ellipse, and hide parts of it.
    save("iq", await within("a snapshot 0.15 s after the impact", 20000, page.evaluate(() => {
      let from = null;
      return canvasesWhen((s) => {
        if (!s.last_drop?.impact_found) return false;
        from = from ?? s.stream.samples;
        return s.stream.samples - from >= 0.15 * s.stream.sample_rate_hz;
      });
    })));
    await waitText(page, "impact", /m\/s/, 15000);
    const seen = { impact: await text(page, "impact"), last_drop: await text(page, "last-drop"),
                   drops: await text(page, "drops"), latency: await text(page, "latency"), counters: await text(page, "counters") };
    await page.screenshot({ path: path.join(out, "dashboard.png"), fullPage: true });
    await page.click("#record");
    await waitText(page, "rec-status", /^recording /, 10000);
    await page.waitForTimeout(1500);
    await page.click("#stop-record");
    await waitText(page, "rec-status", /^recorded /, 10000);
    seen.recording = await text(page, "rec-status");
    // A reload, without the token in the address: the cookie and the tab's copy carry it.
    await page.reload();
    await page.waitForFunction(() => Number(document.body.dataset.ticks || 0) > 5, null, { timeout: 15000 });
    seen.address = address;
    seen.reloaded_address = page.url();
    seen.errors = errors;
    console.log(JSON.stringify(seen));
  } finally {
    await context.close();
  }
})().catch((e) => {
  console.error("dashboard.js: " + e.message.split("\n")[0] + (errors.length ? " (page errors: " + errors.join("; ") + ")" : ""));
  process.exit(1);
});
