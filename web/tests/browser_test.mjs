// The operator page in a real browser (Debian's chromium, driven by playwright-core), against a
// running `evtr serve --sim smoke` on a loopback port, as an operator uses it: enter the token,
// take control, teach (stopped after some nodes), repeat the map, see the state change and the
// live values move, press e-stop and see `estop`, and save a screenshot.
//
//   node web/tests/browser_test.mjs EVTR_BINARY OUT_DIR
//
// Exit 0 passed, 1 failed, 77 skipped (no chromium, no playwright-core): ctest's SKIP_RETURN_CODE.
import { spawn } from "node:child_process";
import { existsSync, mkdirSync, mkdtempSync, rmSync, writeFileSync } from "node:fs";
import { createServer } from "node:net";
import { tmpdir } from "node:os";
import path from "node:path";

const [evtr, outDir = "."] = process.argv.slice(2);
const CHROMIUM = process.env.EVTR_CHROMIUM || "/usr/bin/chromium";
const deadline = Date.now() + 150_000;  // the whole test, whatever happens

function skip(why) {
  console.log("SKIPPED: " + why);
  process.exit(77);
}
if (!evtr || !existsSync(evtr)) {
  console.error("usage: node browser_test.mjs EVTR_BINARY OUT_DIR");
  process.exit(1);
}
if (!existsSync(CHROMIUM)) skip(CHROMIUM + " is missing (scripts/setup installs Debian's chromium)");
let chromium;
try {
  ({ chromium } = await import("playwright-core"));
} catch (e) {
  skip("playwright-core is not installed in web/node_modules (scripts/setup runs npm ci): " + e.message);
}

const freePort = () => new Promise((res, rej) => {
  const s = createServer();
  s.once("error", rej);
  s.listen(0, "127.0.0.1", () => { const p = s.address().port; s.close(() => res(p)); });
});

const work = mkdtempSync(path.join(tmpdir(), "evtr-browser-"));
const token = "browser-test-token-" + process.pid;
const tokenFile = path.join(work, "token");
writeFileSync(tokenFile, token + "\n");
// Global localisation that cannot decide (no margin is reachable) and gives up after 0.5 m of
// creeping: a refused start, which waits for the operator, in two seconds.
const configFile = path.join(work, "refuse.yaml");
writeFileSync(configFile, "localise:\n  margin: 1.0\n  max_creep_m: 0.5\n");
const port = await freePort();
const server = spawn(evtr, ["--config", configFile, "serve", "--sim", "smoke", "--maps", path.join(work, "maps"), "--runs", path.join(work, "runs"),
                            "--port", String(port), "--token-file", tokenFile], { stdio: ["ignore", "pipe", "pipe"] });
let serverLog = "";
server.stdout.on("data", (d) => { serverLog += d; });
server.stderr.on("data", (d) => { serverLog += d; });
let serverExit = null;
server.on("exit", (code) => { serverExit = code; });

let browser;
let failed = false;
const base = `http://127.0.0.1:${port}`;

function check(ok, what) {
  if (!ok) throw new Error("check failed: " + what);
  console.log("ok: " + what);
}
async function until(what, fn, ms) {
  const end = Math.min(Date.now() + ms, deadline);
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error("timed out waiting for " + what);
    if (serverExit !== null) throw new Error("evtr serve exited (" + serverExit + ") while waiting for " + what);
    await new Promise((r) => setTimeout(r, 100));
  }
}

try {
  await until("the server to answer", async () => {
    try { return (await fetch(base + "/api/status")).ok; } catch { return false; }
  }, 20_000);

  browser = await chromium.launch({ executablePath: CHROMIUM, headless: true, args: ["--no-sandbox"] });
  const page = await browser.newPage({ viewport: { width: 1440, height: 1000 } });
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  await page.goto(base + "/");

  // The token, once per tab.
  await page.waitForSelector("#token-dialog:not([hidden])", { timeout: 5000 });
  await page.fill("#token-input", token);
  await page.click("#token-form button");
  await page.waitForSelector("#conn.ok", { timeout: 10_000 });
  check(await page.textContent("#state") === "idle", "the page shows the runtime idle");

  // Control, then a teach: the scripted operator drives; stopped once it has 20 nodes.
  check(await page.isDisabled("button[data-cmd=teach_start]"), "teach_start is greyed out without control");
  await page.click("#take");
  await page.waitForSelector("#control.you", { timeout: 5000 });
  check((await page.textContent("#control")).includes("this tab"), "this tab holds control");
  await page.fill("#teach-map", "browser");
  await page.click("button[data-cmd=teach_start]");
  await page.waitForFunction(() => document.querySelector("#state").textContent === "teaching", null, { timeout: 15_000 });
  check(true, "the state changes to teaching");
  const nodes = async () => Number(((await page.textContent("#figures")).match(/(\d+) nodes/) || [0, 0])[1]);
  await until("20 taught nodes", async () => (await nodes()) >= 20, 40_000);
  const eventsText = await page.textContent("#figures");
  check(/events[\d.]+ [Mk]? ?ev\/s/.test(eventsText) && !/events0 ev\/s/.test(eventsText), "the event rate moves while teaching");
  await page.click("button[data-cmd=teach_stop]");
  await page.waitForFunction(() => document.querySelector("#state").textContent === "idle", null, { timeout: 15_000 });
  check((await page.textContent("#reason")).includes("taught browser"), "the reason says what the teach made");
  await page.waitForSelector("#maps li[data-name=browser]", { timeout: 5000 });
  check(true, "the map browser lists the new map");

  // The map browser: a node's stored frame.
  await page.click("#maps li[data-name=browser]");
  await until("the browser's route", async () => (await page.textContent("#node-info")).includes("click one"), 5000);
  const box = await page.locator("#map-route").boundingBox();
  const firstNode = await page.evaluate(() => {
    const c = document.querySelector("#map-route"), T = c.transform;
    return T ? [T.px(0), T.py(0), c.width, c.height] : null;
  });
  check(firstNode !== null, "the map's route is drawn");
  await page.mouse.click(box.x + (firstNode[0] * box.width) / firstNode[2], box.y + (firstNode[1] * box.height) / firstNode[3]);
  await until("a node's frame", async () => (await page.textContent("#node-info")).startsWith("node "), 5000);
  await until("the node's frame", async () => page.evaluate(() => document.querySelector("#node-frame").src.startsWith("blob:")), 5000);
  check(true, "clicking a node shows its stored frame");

  // The repeat (from node 0: no localisation creep in a test): state, corrections, the live frame.
  await page.selectOption("#repeat-map", "browser");
  await page.uncheck("#repeat-global");
  await page.click("button[data-cmd=repeat_start]");
  await page.waitForFunction(() => document.querySelector("#state").textContent === "repeating", null, { timeout: 20_000 });
  check(true, "the state changes to repeating");
  await until("corrections", async () => {
    const m = (await page.textContent("#figures")).match(/corrections(\d+) \/s/);
    return m && Number(m[1]) > 50;
  }, 15_000);
  check(true, "the correction rate moves");
  await until("the live frame", async () => page.evaluate(() => document.querySelector("#live").src.startsWith("blob:")), 10_000);
  check(true, "the live frame and the curves are shown");
  await page.waitForTimeout(1500);  // a second and a half of curves and series for the screenshot

  // A start the localiser refuses: the hypotheses with their stored frames beside the live frame,
  // and the operator's choice starts the repeat there.
  await page.click("button[data-cmd=abort]");
  await page.waitForFunction(() => document.querySelector("#state").textContent === "idle", null, { timeout: 15_000 });
  await page.check("#repeat-global");
  await page.selectOption("#repeat-start", "at-start");
  await page.click("button[data-cmd=repeat_start]");
  await page.waitForFunction(() => document.querySelector("#state").textContent === "localising", null, { timeout: 20_000 })
    .catch(async (e) => { throw new Error(e.message + " (state " + (await page.textContent("#state")) + ": " + (await page.textContent("#reason")) + "; " + (await page.textContent("#cmd-result")) + ")"); });
  await until("the localisation bar", async () => /crept [0-9.]+ of at most 0\.5 m/.test(await page.textContent("#loc-text")), 10_000);
  check(true, "localising shows the distance crept against the most it may creep");
  await until("the refusal", async () => page.isVisible("#loc-refused"), 15_000);
  check(/did not separate/.test(await page.textContent("#loc-refused")), "a refused start says so and waits");
  check(/waiting for the operator/.test(await page.textContent("#reason")), "the reason says it waits for the operator");
  await until("the hypotheses' stored frames", async () => page.evaluate(() => {
    const imgs = [...document.querySelectorAll("#hypotheses img")];
    return imgs.length > 0 && imgs.every((i) => i.src.startsWith("blob:"));
  }), 10_000);
  const hyps = await page.$$eval("#hypotheses button", (bs) => bs.map((b) => ({ node: Number(b.dataset.node), disabled: b.disabled })));
  check(hyps.length >= 1 && hyps.every((h) => !h.disabled), "each hypothesis has its stored frame and an enabled Start button (" + hyps.length + ")");
  mkdirSync(outDir, { recursive: true });
  await page.screenshot({ path: path.join(outDir, "operator-page-localisation.png"), fullPage: true });
  await page.click("#hypotheses button >> nth=0");
  await page.waitForFunction(() => document.querySelector("#state").textContent === "repeating", null, { timeout: 10_000 });
  check(!(await page.isVisible("#localisation")), "Start at node " + hyps[0].node + " starts the repeat (localise_at)");

  // E-stop.
  await page.click("#estop");
  await page.waitForFunction(() => document.querySelector("#state").textContent === "estop", null, { timeout: 10_000 });
  check(true, "e-stop shows estop");
  mkdirSync(outDir, { recursive: true });
  const shot = path.join(outDir, "operator-page.png");
  await page.screenshot({ path: shot, fullPage: true });
  check(existsSync(shot), "screenshot saved: " + shot);
  check(errors.length === 0, "no script errors on the page" + (errors.length ? ": " + errors.join("; ") : ""));
} catch (e) {
  failed = true;
  console.error("FAILED: " + e.message);
  console.error("--- evtr serve output ---\n" + serverLog.slice(-4000));
} finally {
  if (browser) await browser.close().catch(() => {});
  server.kill("SIGINT");
  await new Promise((r) => { if (serverExit !== null) r(); else { server.once("exit", r); setTimeout(() => { server.kill("SIGKILL"); r(); }, 10_000); } });
  rmSync(work, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
