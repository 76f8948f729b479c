#!/usr/bin/env bash
# Live-solving benchmark on loopback: `openmocap serve` in the background and
# `openmocap stream-client` at each rate, for each solve mode; prints a
# markdown table (sustained results/s, end-to-end and server latency
# percentiles, lost/late) and keeps the JSON reports.
# The background training process (if any) is paused (SIGSTOP by pid) for
# the measurement and ALWAYS resumed on exit (trap).
# Usage: bench/stream_bench.sh [SECONDS=10] [RATES="120 240 360"] [MODES="single batch batch2"]
#   single: serve --mode single; batch: --mode batch; batch2: --mode batch --threads 2
# Env: OMC=path/to/openmocap (default build/bin/openmocap), OUT=dir (default /tmp/omc-stream-bench),
#      REALTIME=1 runs serve and stream-client with --realtime (SCHED_FIFO),
#      TRACE=1 also writes the per-frame stage times (serve/stream-client --trace) and prints where
#      the frames over 4 ms spent their time.
# The stage columns (server queue = kernel arrival -> read, solve, client
# receive wait = RESULT arrival -> read) are empty for a binary without them.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-10}"
rates="${2:-120 240 360}"
modes="${3:-single batch batch2}"
omc="${OMC:-build/bin/openmocap}"
out="${OUT:-/tmp/omc-stream-bench}"
rt=""
if [ "${REALTIME:-0}" = 1 ]; then rt="--realtime"; fi
trace="${TRACE:-0}"
mkdir -p "$out"

train_pids="$(pgrep -f "openmocap train" || true)"
resume() {
  if [ -n "$train_pids" ]; then kill -CONT $train_pids 2>/dev/null || true; fi
  if [ -n "${serve_pid:-}" ]; then kill "$serve_pid" 2>/dev/null || true; fi
}
trap resume EXIT INT TERM
if [ -n "$train_pids" ]; then kill -STOP $train_pids; echo "paused training: $train_pids" >&2; fi
sleep 1
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)" >&2

for mode in $modes; do
  for rate in $rates; do
    tag="${mode}_${rate}"
    case "$mode" in
      single) args="--mode single" ;;
      batch) args="--mode batch" ;;
      batch2) args="--mode batch --threads 2" ;;
      *) echo "unknown mode $mode" >&2; exit 2 ;;
    esac
    strace_args="" ctrace_args=""
    if [ "$trace" = 1 ]; then strace_args="--trace $out/serve_$tag.csv" ctrace_args="--trace $out/client_$tag.csv"; fi
    "$omc" serve --bind 127.0.0.1:0 $args $rt --idle-exit 1.5 --stats-interval 0 $strace_args \
      --json "$out/serve_$tag.json" > "$out/serve_$tag.out" 2> "$out/serve_$tag.err" &
    serve_pid=$!
    for i in $(seq 100); do grep -q listening "$out/serve_$tag.err" && break; sleep 0.1; done
    port="$(grep -o 'listening on 127.0.0.1:[0-9]*' "$out/serve_$tag.err" | cut -d: -f2)"
    "$omc" stream-client --target "127.0.0.1:$port" --rate "$rate" --duration "$seconds" $rt $ctrace_args \
      --json "$out/client_$tag.json" > "$out/client_$tag.out"
    wait "$serve_pid"
    serve_pid=""
  done
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)" >&2

python3 - "$out" "$rates" "$modes" "$trace" <<'PY'
import csv, json, os, sys
out, rates, modes, trace = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), sys.argv[4] == "1"
def p99(d, key):
    return f"{d[key]['p99_ms']:.2f}" if key in d else ""
print("| mode | rate Hz | sent | results/s | e2e p50 | p90 | p99 | max (ms) | send->result p99 | server p50 | p99 (ms) | pacing lag p99 | max | server queue p99 | solve p99 | client receive wait p99 | lost | late | mean batch |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for mode in modes:
    for rate in rates:
        c = json.load(open(f"{out}/client_{mode}_{rate}.json"))
        s = json.load(open(f"{out}/serve_{mode}_{rate}.json"))
        e, sv = c["e2e_latency"], c["server_latency"]
        print(f"| {mode} | {rate} | {c['sent']} | {c['results_per_s']:.1f} | {e['p50_ms']:.2f} | {e['p90_ms']:.2f} | "
              f"{e['p99_ms']:.2f} | {e['max_ms']:.2f} | {c['send_to_result_latency']['p99_ms']:.2f} | {sv['p50_ms']:.2f} | "
              f"{sv['p99_ms']:.2f} | {c['send_lag']['p99_ms']:.2f} | {c['send_lag']['max_ms']:.2f} | "
              f"{p99(s, 'queue')} | {s['solve']['p99_ms']:.2f} | {p99(c, 'receive_wait')} | {c['lost']} | "
              f"{c['late_results']} | {s['mean_batch']:.2f} |")
if trace:
    # Join the two traces on frame (one steady clock) and split the
    # end-to-end time of the frames over 4 ms into its stages.
    stages = ["pacing", "to server", "server queue", "before solve", "solve", "solve -> client kernel", "client wait"]
    print()
    print("| mode | rate Hz | frames >= 4 ms | " + " | ".join(f"{n} (mean ms)" for n in stages) + " |")
    print("|---|---|---|" + "---|" * len(stages))
    for mode in modes:
        for rate in rates:
            sp, cp = f"{out}/serve_{mode}_{rate}.csv", f"{out}/client_{mode}_{rate}.csv"
            if not (os.path.exists(sp) and os.path.exists(cp)):
                continue
            srv = {int(r["frame"]): r for r in csv.DictReader(open(sp))}
            slow = []
            for r in csv.DictReader(open(cp)):
                s = srv.get(int(r["frame"]))
                if s is None or int(r["sent_ns"]) == 0:
                    continue
                t = [int(r["scheduled_ns"]), int(r["sent_ns"]), int(s["arrived_ns"]), int(s["received_ns"]),
                     int(s["solve_start_ns"]), int(s["solve_end_ns"]), int(r["arrived_ns"]), int(r["read_ns"])]
                if t[-1] - t[0] >= 4_000_000:
                    slow.append([(t[i + 1] - t[i]) / 1e6 for i in range(len(stages))])
            means = [sum(x[i] for x in slow) / len(slow) if slow else 0.0 for i in range(len(stages))]
            print(f"| {mode} | {rate} | {len(slow)} | " + " | ".join(f"{m:.2f}" for m in means) + " |")
PY
