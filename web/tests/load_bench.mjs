// Load benchmark of the operator server (not a test; docs/performance.md, "The operator server
// under load"). It starts `evtr serve --sim WORLD` on a loopback port, teaches a map through the
// API, then repeats it three times at the same speed: with no clients, while 200 clients poll
// GET /api/status as fast as each gets answers and 50 SSE streams stay open for 30 s (from this
// second process), and with no clients again. It prints the figures: requests, errors, status
// latency p50/p99, stream events, the correction rates and the loaded one's ratio to the mean of
// the two quiet ones (either side of it, so a drift of the shared machine shows), and the
// server's resident memory over the load.
//
//   node web/tests/load_bench.mjs EVTR_BINARY [--world smoke] [--speed 0.5] [--clients 200] [--streams 50] [--seconds 30]
//                                 [--poll-hz R] [--load-nice N] [--idle] [--json]
// --poll-hz: each poller's rate (0, the default: as fast as its answers come back); --load-nice:
// this process's niceness, so that the clients, which stand for other machines, take less of the
// robot's 2 cores; --idle: no repeats, the load on the idle server only (its own capacity).
import { spawn } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import http from "node:http";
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
const pollHz = Number(opt("poll-hz", "0"));       // each poller's rate; 0: as fast as its answers come back
const loadNice = Number(opt("load-nice", "0"));   // this process's niceness (the clients' share of the 2 cores)
const asJson = args.includes("--json");
const idleOnly = args.includes("--idle");  // the load on the idle server only (after the teach): its own capacity, no repeat
if (!evtr) {
  console.error("usage: node load_bench.mjs EVTR_BINARY [--world W] [--speed V] [--clients N] [--streams N] [--seconds S] [--poll-hz R] [--load-nice N] [--json]");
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
// The clients use node's http module with a keep-alive agent, one socket each: node's fetch
// (undici) costs this process several times the CPU per request and became the bottleneck itself.
const agent = new http.Agent({ keepAlive: true, maxSockets: Infinity });
const get = (pathname, headers = {}) => new Promise((resolve, reject) => {
  const req = http.get(base + pathname, { agent, headers }, (res) => {
    res.resume();
    res.on("end", () => resolve(res.statusCode));
    res.on("error", reject);
  });
  req.on("error", reject);
});

// The server's CPU time so far, seconds (utime + stime from /proc, in clock ticks of 1/100 s).
const cpu = () => { try { const f = readFileSync(`/proc/${server.pid}/stat`, "utf8").split(") ")[1].split(" "); return (Number(f[11]) + Number(f[12])) / 100; } catch { return NaN; } };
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
  const cpu0 = cpu(), t0 = Date.now(), rss0 = rss();
  await post("repeat_start", { map: "m", speed_mps: speed, global_localisation: false });
  const load = during ? during() : null;
  const s = await waitReason("repeat of m", 600_000);
  const loadResult = load ? await load : null;
  const result = JSON.parse(readFileSync(path.join(work, "runs", "m-" + n, "result.json"), "utf8"));
  result.server_cpu = (cpu() - cpu0) / ((Date.now() - t0) / 1000);  // cores the server process used, on average
  result.rss_growth_mib = rss() - rss0;  // what the repeat (its run, the map loaded) and any load added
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
    const period = pollHz > 0 ? 1000 / pollHz : 0;
    let next = performance.now() + Math.random() * period;  // spread the pollers over one period
    while (Date.now() < until) {
      if (period > 0) {
        const wait = next - performance.now();
        if (wait > 0) await sleep(wait);
        next += period;
      }
      const t0 = performance.now();
      try {
        if ((await get("/api/status")) !== 200) errors++;
      } catch { errors++; }
      latencies.push(performance.now() - t0);
      requests++;
    }
  };
  const streamEvents = new Array(streams).fill(0);
  let streamErrors = 0;
  // A stream: one GET /api/stream on its own socket, read until the load ends.
  const stream = (i) => new Promise((resolve) => {
    let ended = false;
    const req = http.get(base + "/api/stream", { headers: { "X-Evtr-Client": "stream-" + i } }, (res) => {
      if (res.statusCode !== 200) { streamErrors++; res.resume(); return resolve(); }
      res.setEncoding("utf8");
      let tail = "";  // an event name split across two chunks is counted once
      res.on("data", (chunk) => {
        const text = tail + chunk;
        streamEvents[i] += (text.match(/event: status/g) || []).length;
        tail = text.slice(-12);
      });
      res.on("end", () => { if (!ended) streamErrors++; resolve(); });
      res.on("error", () => { if (!ended) streamErrors++; resolve(); });
    });
    req.on("error", () => { if (!ended) streamErrors++; resolve(); });
    setTimeout(() => { ended = true; req.destroy(); resolve(); }, until - Date.now());
  });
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
if (loadNice > 0) { try { (await import("node:os")).setPriority(loadNice); } catch (e) { console.error("load_bench: --load-nice: " + e.message); } }
try {
  for (let i = 0; i < 100; i++) { try { await status(); break; } catch { await sleep(100); } }
  log("teach: the scripted operator drives " + world);
  await post("take_control", {});
  await post("teach_start", { map: "m" });
  log(( await waitReason("taught m", 600_000)).reason);
  if (idleOnly) {
    log(clients + " clients polling /api/status and " + streams + " streams for " + seconds + " s, the runtime idle");
    const l = await load();
    if (asJson) console.log(JSON.stringify({ world, idle: true, load: l }));
    else {
      console.log(`idle load: ${l.requests} status requests in ${l.seconds.toFixed(1)} s (${l.status_per_s.toFixed(0)}/s), ${l.errors} errors; p50 ${l.status_p50_ms.toFixed(1)} ms, p99 ${l.status_p99_ms.toFixed(1)} ms, max ${l.status_max_ms.toFixed(1)} ms`);
      console.log(`streams: ${l.streams} open, ${l.stream_errors} errors, ${l.stream_hz_mean.toFixed(1)} status events/s each on average, the fewest ${l.stream_events_min}`);
    }
    throw { idleDone: true };
  }
  const quiet = [];
  log("repeat 1 at " + speed + " m/s, no clients");
  quiet.push(await repeat(1, null));
  log(quiet[0].reason);
  await post("take_control", {});
  log("repeat 2 at " + speed + " m/s, " + clients + " clients polling /api/status and " + streams + " streams for " + seconds + " s");
  const loaded = await repeat(2, load);
  log(loaded.reason);
  await post("take_control", {});
  log("repeat 3 at " + speed + " m/s, no clients");
  quiet.push(await repeat(3, null));
  log(quiet[1].reason);
  const figures = (r) => ({ success: r.result.success, correction_rate_hz: r.result.correction_rate_hz, xte_mean_cm: 100 * r.result.xte_mean_m,
                            server_cores: r.result.server_cpu, rss_growth_mib: r.result.rss_growth_mib });
  const quietMean = (quiet[0].result.correction_rate_hz + quiet[1].result.correction_rate_hz) / 2;
  const out = {
    world, speed_mps: speed,
    quiet: quiet.map(figures),
    loaded: figures(loaded),
    correction_rate_ratio: loaded.result.correction_rate_hz / quietMean,
    load: loaded.load,
  };
  if (asJson) console.log(JSON.stringify(out));
  else {
    const l = out.load;
    const line = (name, r) => `${name}: ${r.success ? "success" : "FAILED"}, ${r.correction_rate_hz.toFixed(0)} corrections/s, mean XTE ${r.xte_mean_cm.toFixed(1)} cm, server ${r.server_cores.toFixed(2)} cores, RSS +${r.rss_growth_mib.toFixed(1)} MiB`;
    console.log(line("quiet repeat before", out.quiet[0]));
    console.log(line("loaded repeat", out.loaded) + `; ratio to the quiet mean ${out.correction_rate_ratio.toFixed(3)}`);
    console.log(line("quiet repeat after", out.quiet[1]));
    console.log(`load: ${l.requests} status requests in ${l.seconds.toFixed(1)} s (${l.status_per_s.toFixed(0)}/s), ${l.errors} errors; p50 ${l.status_p50_ms.toFixed(1)} ms, p99 ${l.status_p99_ms.toFixed(1)} ms, max ${l.status_max_ms.toFixed(1)} ms`);
    console.log(`streams: ${l.streams} open, ${l.stream_errors} errors, ${l.stream_hz_mean.toFixed(1)} status events/s each on average, the fewest ${l.stream_events_min}`);
    console.log(`server RSS: ${l.rss_mib_first.toFixed(1)} MiB at the start of the load, ${l.rss_mib_last.toFixed(1)} at the end, ${l.rss_mib_max.toFixed(1)} at most`);
  }
} catch (e) {
  if (!e.idleDone) {
    console.error("load_bench: " + e.message);
    code = 1;
  }
} finally {
  server.kill("SIGINT");
  await new Promise((r) => { server.once("exit", r); setTimeout(() => { server.kill("SIGKILL"); r(); }, 15_000); });
  rmSync(work, { recursive: true, force: true });
}
process.exit(code);
