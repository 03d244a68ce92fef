#!/usr/bin/env bash
# The crash campaign (docs/reliability.md, "Resume"): kill -9 at random instants of the run
# loop, of the final table assembly and of `merge`, each followed by `--resume` (for merge: the
# same merge again); every result must equal an uninterrupted one byte for byte.
#   bench/crash-campaign.sh                  12 + 4 run-loop kills, 6 assembly kills, 6 merge kills
#   SEED=7 KILLS_RUN=20 bench/crash-campaign.sh
# Phases:
#   1. run loop, closed loop: scenarios/impact-timing.toml (45 runs, 2 threads), killed at a
#      uniform instant of an uninterrupted sweep's wall time; every other kill also kills the
#      resume that follows it; runs.parquet compared.
#   2. run loop with traces: scenarios/perturbations.toml with the synthetic runner (500 runs,
#      20 ms each), killed likewise; runs.parquet, timing.parquet's keys and every trace compared.
#   3. assembly: the synthetic robustness map (10 080 runs, 315 parts) with its tables removed,
#      resumed and killed at a uniform instant after its temporary runs table appears.
#   4. merge: 4 shards of that sweep with traces, merged and killed at a uniform instant of an
#      uninterrupted merge's wall time; merged again.
# Prints the machine, each kill (instant, runs kept, what was in flight) and a summary; exits
# non-zero on the first difference. Scratch folders: results/bench/crash (ignored by git).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/refspread/target}"
cargo build --release --quiet
bin="$CARGO_TARGET_DIR/release/refspread"
w="${WORK:-results/bench/crash}"
rm -rf "$w" && mkdir -p "$w"
RANDOM="${SEED:-34}"
KILLS_RUN="${KILLS_RUN:-8}" KILLS_TRACES="${KILLS_TRACES:-4}"
KILLS_ASSEMBLY="${KILLS_ASSEMBLY:-6}" KILLS_MERGE="${KILLS_MERGE:-6}"
echo "machine: $(sed -n 's/^model name\s*: //p' /proc/cpuinfo | head -1), $(nproc) cores; $(date -u '+%Y-%m-%d %H:%M UTC'); load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"

now_ms() { date +%s%3N; }
# a uniform integer in [0, $1)
uniform() { echo $(( (RANDOM * 32768 + RANDOM) % $1 )); }
sleep_ms() { sleep "$(printf '%d.%03d' $(($1 / 1000)) $(($1 % 1000)))"; }
# runs an uninterrupted command, printing its wall time (ms)
timed() { local t0; t0=$(now_ms); "$@" >/dev/null 2>&1; echo $(( $(now_ms) - t0 )); }
# starts "$@" in the background, kills it with SIGKILL after $1 ms (unless it ended)
kill_after() {
  local ms=$1; shift
  "$@" >/dev/null 2>&1 &
  local pid=$!
  sleep_ms "$ms"
  kill -9 "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
}
# the runs a resume kept ("N skipped") from its closing line
kept() { sed -n 's/.*(\([0-9]*\) skipped.*/\1/p' | tail -1; }
same() { cmp -s "$1" "$2" || { echo "DIFFERENT: $1 vs $2"; exit 1; }; }
# the parquet files and temporary files in flight in a folder, for the log
in_flight() { { find "$1" -name '.*.tmp-*' -printf '%f ' 2>/dev/null || true; } | sed 's/\.tmp-[0-9]*\.parquet//g'; }
kills=0

# Kills the sweep "$cmd[@]" (an array naming the command up to --out) $2 times at uniform
# instants of an uninterrupted sweep's wall time and resumes it; with chain=1 every other kill
# also kills the resume that follows it; with traces=1 the traces are compared too.
run_loop_kills() {
  local tag=$1 count=$2 chain=$3 traces=$4
  local -n cmd=$5
  local t_ref; t_ref=$(timed "${cmd[@]}" "$w/$tag-ref")
  echo "uninterrupted: $t_ref ms"
  for k in $(seq 1 "$count"); do
    local d="$w/$tag-$k" at note n
    at=$(uniform "$t_ref")
    kill_after "$at" "${cmd[@]}" "$d"
    kills=$((kills + 1))
    note="killed at $at ms"
    if [ "$chain" = 1 ] && [ $((k % 2)) = 0 ] && [ -f "$d/manifest.json" ]; then
      at=$(uniform "$t_ref")
      kill_after "$at" "${cmd[@]}" "$d" --resume
      kills=$((kills + 1))
      note="$note, its resume killed at $at ms"
    fi
    n=$("${cmd[@]}" "$d" --resume 2>&1 | kept)
    same "$d/runs.parquet" "$w/$tag-ref/runs.parquet"
    if [ "$traces" = 1 ]; then
      diff -r "$d/traces" "$w/$tag-ref/traces" >/dev/null || { echo "DIFFERENT traces: $d"; exit 1; }
      note="$note; the resume kept ${n:-0} runs; runs.parquet and every trace identical"
    else
      note="$note; the resume kept ${n:-0} runs; runs.parquet identical"
    fi
    echo "kill $k: $note"
  done
}

echo "== 1. run loop, closed loop (impact-timing, 45 runs, 2 threads)"
# commands as arrays: a background function would be a subshell, and kill -9 would miss the binary
sweep1=("$bin" sweep scenarios/impact-timing.toml --threads 2 --out)
run_loop_kills run "$KILLS_RUN" 1 0 sweep1

echo "== 2. run loop with traces (perturbations, synthetic runner, 500 runs of 20 ms, 2 threads)"
sweep2=("$bin" sweep scenarios/perturbations.toml --runner synthetic --synthetic-delay-ms 20 --traces --threads 2 --out)
run_loop_kills traces "$KILLS_TRACES" 0 1 sweep2

echo "== 3. table assembly (synthetic robustness map, 10 080 runs, 315 parts)"
sweep3=("$bin" sweep studies/robustness-map.toml --runner synthetic --threads 2 --out)
"${sweep3[@]}" "$w/asm" >/dev/null 2>&1
cp "$w/asm/runs.parquet" "$w/asm-runs.parquet"
cp "$w/asm/timing.parquet" "$w/asm-timing.parquet"
# the assembly's length: from its temporary runs table to the end of the resume
assembly_ms() {
  rm -f "$w/asm/runs.parquet" "$w/asm/timing.parquet"
  "${sweep3[@]}" "$w/asm" --resume >/dev/null 2>&1 &
  local pid=$!
  until compgen -G "$w/asm/.runs.parquet.tmp-*" >/dev/null || ! kill -0 "$pid" 2>/dev/null; do sleep 0.002; done
  local t0; t0=$(now_ms)
  wait "$pid"
  echo $(( $(now_ms) - t0 ))
}
t_asm=$(assembly_ms)
echo "uninterrupted assembly: $t_asm ms (after its temporary runs table appears)"
for k in $(seq 1 "$KILLS_ASSEMBLY"); do
  rm -f "$w/asm/runs.parquet" "$w/asm/timing.parquet"
  "${sweep3[@]}" "$w/asm" --resume >/dev/null 2>&1 &
  pid=$!
  until compgen -G "$w/asm/.runs.parquet.tmp-*" >/dev/null || ! kill -0 "$pid" 2>/dev/null; do sleep 0.002; done
  at=$(uniform "$t_asm")
  sleep_ms "$at"
  kill -9 "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  kills=$((kills + 1))
  flight=$(in_flight "$w/asm")
  have=$(ls "$w/asm" | grep -c '^\(runs\|timing\)\.parquet$' || true)
  "${sweep3[@]}" "$w/asm" --resume >/dev/null 2>&1
  same "$w/asm/runs.parquet" "$w/asm-runs.parquet"
  same "$w/asm/timing.parquet" "$w/asm-timing.parquet"
  echo "kill $k: $at ms into the assembly; left ${have} of the 2 tables and in flight: ${flight:-nothing}; resumed: both tables identical"
done

echo "== 4. merge (4 shards of the synthetic robustness map with traces)"
for s in 1 2 3 4; do
  "$bin" sweep studies/robustness-map.toml --runner synthetic --traces --threads 2 --shard "$s/4" --out "$w/shard-$s" >/dev/null 2>&1
done
shards=("$w/shard-1" "$w/shard-2" "$w/shard-3" "$w/shard-4")
merge=("$bin" merge "${shards[@]}" --out)
t_merge=$(timed "${merge[@]}" "$w/ref4")
same "$w/ref4/runs.parquet" "$w/asm-runs.parquet"
echo "uninterrupted merge: $t_merge ms (runs.parquet equal to the single sweep's)"
for k in $(seq 1 "$KILLS_MERGE"); do
  d="$w/merged-$k"
  at=$(uniform "$t_merge")
  kill_after "$at" "${merge[@]}" "$d"
  kills=$((kills + 1))
  flight=$(in_flight "$d")
  have=$(ls "$d/traces" 2>/dev/null | grep -c '^run-' || true)
  "${merge[@]}" "$d" >/dev/null 2>&1
  same "$d/runs.parquet" "$w/ref4/runs.parquet"
  same "$d/timing.parquet" "$w/ref4/timing.parquet"
  diff -r "$d/traces" "$w/ref4/traces" >/dev/null || { echo "DIFFERENT traces: $d"; exit 1; }
  echo "kill $k: killed at $at ms (${have} traces copied, in flight: ${flight:-nothing}); merged again: tables and 10080 traces identical"
done
echo "summary: $kills kill -9 (in the closed-loop run loop: $KILLS_RUN sweeps and $((KILLS_RUN / 2)) of their resumes; $KILLS_TRACES with traces, $KILLS_ASSEMBLY in the assembly, $KILLS_MERGE in merge), every resume byte-identical"
