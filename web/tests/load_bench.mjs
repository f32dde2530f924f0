// Load benchmark of the operator server (not a test; docs/performance.md, "The operator server
// under load"). It starts `evtr serve --sim WORLD` on a loopback port, teaches a map through the
// API, then repeats it twice at the same speed: once with no clients, once while 200 clients poll
// GET /api/status as fast as each gets answers and 50 SSE streams stay open, for 30 s, from this
// second process. It prints the figures: requests, errors, status latency p50/p99, stream events,
// the two repeats' correction rates and their ratio, and the server's resident memory over the load.
//
//   node web/tests/load_bench.mjs EVTR_BINARY [--world smoke] [--speed 0.5] [--clients 200] [--streams 50] [--seconds 30] [--json]
import { spawn } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { createServer } from "node:net";
import { tmpdir } from "node:os";
import path from "node:path";

const args = process.argv.slice(2);
const evtr = args[0];
const opt = (name, dflt) => { const i = args.indexOf("--" + name); return i >= 0 ? args[i + 1] : dflt; };
const world = opt("world", "smoke");
const speed = Number(opt("speed", "0.5"));
const clients = Number(opt("clients", "200"));
const streams = Number(opt("streams", "50"));
const seconds = Number(opt("seconds", "30"));
const asJson = args.includes("--json");
if (!evtr) {
  console.error("usage: node load_bench.mjs EVTR_BINARY [--world W] [--speed V] [--clients N] [--streams N] [--seconds S] [--json]");
  process.exit(1);
}

const freePort = () => new Promise((res, rej) => {
  const s = createServer();
  s.once("error", rej);
  s.listen(0, "127.0.0.1", () => { const p = s.address().port; s.close(() => res(p)); });
});
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const log = (...a) => { if (!asJson) console.error(...a); };

const work = mkdtempSync(path.join(tmpdir(), "evtr-load-"));
const token = "load-bench-token-" + process.pid;
writeFileSync(path.join(work, "token"), token + "\n");
const port = await freePort();
const server = spawn(evtr, ["serve", "--sim", world, "--maps", path.join(work, "maps"), "--runs", path.join(work, "runs"), "--port", String(port),
                            "--token-file", path.join(work, "token"), "--no-plots"], { stdio: ["ignore", "ignore", "inherit"] });
const base = `http://127.0.0.1:${port}`;
const auth = { Authorization: "Bearer " + token, "X-Evtr-Client": "bench", "Content-Type": "application/json" };
const rss = () => { try { return Number(readFileSync(`/proc/${server.pid}/status`, "utf8").match(/VmRSS:\s+(\d+)/)[1]) / 1024; } catch { return NaN; } };

async function post(name, body) {
  const r = await fetch(base + "/api/commands/" + name, { method: "POST", headers: auth, body: JSON.stringify(body || {}) });
  if (r.status >= 300) throw new Error(name + ": " + r.status + " " + (await r.text()));
}
const status = async () => (await fetch(base + "/api/status")).json();
async function waitReason(prefix, ms) {
  const end = Date.now() + ms;
  for (;;) {
    const s = await status();
    if (s.reason.startsWith(prefix)) return s;
    if (Date.now() > end) throw new Error("timed out waiting for '" + prefix + "' (now: " + s.state + ", " + s.reason + ")");
    await sleep(200);
  }
}
async function repeat(n, during) {
  await post("repeat_start", { map: "m", speed_mps: speed, global_localisation: false });
  const load = during ? during() : null;
  const s = await waitReason("repeat of m", 600_000);
  const loadResult = load ? await load : null;
  const result = JSON.parse(readFileSync(path.join(work, "runs", "m-" + n, "result.json"), "utf8"));
  return { reason: s.reason, result, load: loadResult };
}

// 200 pollers (each one request at a time, as fast as it gets answers) and 50 streams, for `seconds`.
async function load() {
  const until = Date.now() + seconds * 1000;
  const latencies = [];
  let errors = 0, requests = 0;
  const rssSamples = [];
  const sampler = setInterval(() => rssSamples.push(rss()), 1000);
  const poller = async () => {
    while (Date.now() < until) {
      const t0 = performance.now();
      try {
        const r = await fetch(base + "/api/status");
        await r.arrayBuffer();
        if (r.status !== 200) errors++;
      } catch { errors++; }
      latencies.push(performance.now() - t0);
      requests++;
    }
  };
  const streamEvents = new Array(streams).fill(0);
  let streamErrors = 0;
  const stream = async (i) => {
    const ctl = new AbortController();
    const timer = setTimeout(() => ctl.abort(), until - Date.now());
    try {
      const r = await fetch(base + "/api/stream", { headers: { "X-Evtr-Client": "stream-" + i }, signal: ctl.signal });
      if (r.status !== 200) { streamErrors++; return; }
      const reader = r.body.getReader();
      const dec = new TextDecoder();
      for (;;) {
        const { value, done } = await reader.read();
        if (done) { if (Date.now() < until - 500) streamErrors++; break; }
        streamEvents[i] += (dec.decode(value, { stream: true }).match(/event: status/g) || []).length;
      }
    } catch (e) {
      if (e.name !== "AbortError") streamErrors++;
    } finally { clearTimeout(timer); }
  };
  const t0 = Date.now();
  await Promise.all([...Array.from({ length: clients }, poller), ...Array.from({ length: streams }, (_, i) => stream(i))]);
  clearInterval(sampler);
  const wall = (Date.now() - t0) / 1000;
  latencies.sort((a, b) => a - b);
  const pct = (p) => latencies[Math.min(latencies.length - 1, Math.floor((p / 100) * latencies.length))];
  return {
    seconds: wall, requests, errors, status_per_s: requests / wall, status_p50_ms: pct(50), status_p99_ms: pct(99), status_max_ms: latencies[latencies.length - 1],
    streams, stream_errors: streamErrors, stream_events_min: Math.min(...streamEvents), stream_hz_mean: streamEvents.reduce((a, b) => a + b, 0) / streams / wall,
    rss_mib_first: rssSamples[0], rss_mib_last: rssSamples[rssSamples.length - 1], rss_mib_max: Math.max(...rssSamples),
  };
}

let code = 0;
try {
  for (let i = 0; i < 100; i++) { try { await status(); break; } catch { await sleep(100); } }
  log("teach: the scripted operator drives " + world);
  await post("take_control", {});
  await post("teach_start", { map: "m" });
  log(( await waitReason("taught m", 600_000)).reason);
  log("repeat 1 at " + speed + " m/s, no clients");
  const quiet = await repeat(1, null);
  log(quiet.reason);
  await post("take_control", {});
  log("repeat 2 at " + speed + " m/s, " + clients + " clients polling /api/status and " + streams + " streams for " + seconds + " s");
  const loaded = await repeat(2, load);
  log(loaded.reason);
  const out = {
    world, speed_mps: speed,
    quiet: { success: quiet.result.success, correction_rate_hz: quiet.result.correction_rate_hz, xte_mean_cm: 100 * quiet.result.xte_mean_m },
    loaded: { success: loaded.result.success, correction_rate_hz: loaded.result.correction_rate_hz, xte_mean_cm: 100 * loaded.result.xte_mean_m },
    correction_rate_ratio: loaded.result.correction_rate_hz / quiet.result.correction_rate_hz,
    load: loaded.load,
  };
  if (asJson) console.log(JSON.stringify(out));
  else {
    const l = out.load;
    console.log(`quiet repeat: ${out.quiet.success ? "success" : "FAILED"}, ${out.quiet.correction_rate_hz.toFixed(0)} corrections/s, mean XTE ${out.quiet.xte_mean_cm.toFixed(1)} cm`);
    console.log(`loaded repeat: ${out.loaded.success ? "success" : "FAILED"}, ${out.loaded.correction_rate_hz.toFixed(0)} corrections/s, mean XTE ${out.loaded.xte_mean_cm.toFixed(1)} cm; ratio ${out.correction_rate_ratio.toFixed(3)}`);
    console.log(`load: ${l.requests} status requests in ${l.seconds.toFixed(1)} s (${l.status_per_s.toFixed(0)}/s), ${l.errors} errors; p50 ${l.status_p50_ms.toFixed(1)} ms, p99 ${l.status_p99_ms.toFixed(1)} ms, max ${l.status_max_ms.toFixed(1)} ms`);
    console.log(`streams: ${l.streams} open, ${l.stream_errors} errors, ${l.stream_hz_mean.toFixed(1)} status events/s each on average, the fewest ${l.stream_events_min}`);
    console.log(`server RSS: ${l.rss_mib_first.toFixed(1)} MiB at the start of the load, ${l.rss_mib_last.toFixed(1)} at the end, ${l.rss_mib_max.toFixed(1)} at most`);
  }
} catch (e) {
  console.error("load_bench: " + e.message);
  code = 1;
} finally {
  server.kill("SIGINT");
  await new Promise((r) => { server.once("exit", r); setTimeout(() => { server.kill("SIGKILL"); r(); }, 15_000); });
  rmSync(work, { recursive: true, force: true });
}
process.exit(code);
