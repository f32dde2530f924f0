#!/usr/bin/env bash
# Memory of the long-lived runtime between runs (a benchmark, not a test; docs/performance.md,
# "Memory between runs"): `evtr serve --sim smoke` teaches a map through the API, then repeats it
# N times at 1 m/s, and prints the server's resident memory after the teach and after each repeat.
#   web/tests/repeat_memory.sh EVTR_BINARY [N (8)]
# Environment passes through to the server (MALLOC_ARENA_MAX=1, say, to tell fragmentation of
# glibc's per-thread arenas from memory the runtime keeps).
set -euo pipefail
evtr="${1:?usage: repeat_memory.sh EVTR_BINARY [N]}"
n="${2:-8}"
work="$(mktemp -d)"
token="repeat-memory-$$-0123456789abcdef"
"$evtr" serve --sim smoke --port 0 --token "$token" --no-plots --maps "$work/maps" --runs "$work/runs" >"$work/out" 2>"$work/err" &
pid=$!
trap 'kill -INT $pid 2>/dev/null || true; wait $pid 2>/dev/null || true; rm -rf "$work"' EXIT
url=""
for _ in $(seq 1 100); do
  url="$(grep -o 'http://127.0.0.1:[0-9]*/' "$work/out" | head -1 || true)"
  [ -n "$url" ] && break
  sleep 0.1
done
[ -n "$url" ] || { echo "repeat_memory: the server did not start: $(cat "$work/err")" >&2; exit 1; }
post() { curl -sf -X POST -H "Authorization: Bearer $token" -H "X-Evtr-Client: bench" -d "$2" "${url}api/commands/$1" >/dev/null; }
reason() { curl -sf "${url}api/status" | grep -o '"reason":"[^"]*"' | head -1; }
rss() { awk '/VmRSS/{printf "%.1f", $2 / 1024}' "/proc/$pid/status"; }
wait_for() {  # a reason starting with $1, at most 600 s; the control renewed meanwhile
  for _ in $(seq 1 600); do
    reason | grep -q "\"reason\":\"$1" && return 0
    post take_control '{}' || true
    sleep 1
  done
  echo "repeat_memory: timed out waiting for '$1' ($(reason))" >&2
  exit 1
}
post take_control '{}'
post teach_start '{"map": "m"}'
wait_for "taught m"
echo "after the teach: $(rss) MiB"
for i in $(seq 1 "$n"); do
  post take_control '{}'
  post repeat_start '{"map": "m", "speed_mps": 1.0, "global_localisation": false}'
  sleep 2
  wait_for "repeat of m"
  echo "after repeat $i: $(rss) MiB"
done
