#!/usr/bin/env bash
# Reproduces the performance figures of bench/README.md and README.md (issue 8) in one go:
#   bench/reproduce.sh            benches, sweep speed-up, 1000-run memory   (~6 min on 2 cores)
#   bench/reproduce.sh --physics  also the three convergence studies        (~+4 min)
# Output: the bench reports, wall times and peak RSS of the sweeps, and (with python3 + polars)
# the convergence tables. Scratch results go to results/bench/ (ignored by git).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/refspread/target}"
cargo build --release --quiet
bin="$CARGO_TARGET_DIR/release/refspread"
out=results/bench
rm -rf "$out" && mkdir -p "$out"

timed() { # label, command...: wall time and peak RSS; a failing command stops the script
  local label=$1; shift
  local log="$out/last-command.log"
  if [ -x /usr/bin/time ]; then
    if ! /usr/bin/time -o "$out/time.txt" -f "$label: %e s wall, %M KB peak RSS" "$@" >"$log" 2>&1; then
      echo "$label: FAILED ($*); its output:" >&2; tail -20 "$log" >&2; exit 1
    fi
    cat "$out/time.txt"
  else
    local s=$SECONDS
    if ! "$@" >"$log" 2>&1; then
      echo "$label: FAILED ($*); its output:" >&2; tail -20 "$log" >&2; exit 1
    fi
    echo "$label: $((SECONDS - s)) s wall (install GNU time for the peak RSS)"
  fi
}

echo "== cargo bench --bench foundation"; cargo bench --quiet --bench foundation | grep -v '^$'
echo "== cargo bench --bench lift";       cargo bench --quiet --bench lift | grep -v '^$'

echo "== sweeps (perturbations.toml shards; runs are independent, so the speed-up is the parallel efficiency)"
for shard in 1/10 1/5; do
  for t in 1 2; do
    timed "shard $shard, --threads $t" "$bin" sweep scenarios/perturbations.toml --shard "$shard" --threads "$t" --out "$out/shard-$t"
    rm -rf "$out/shard-$t"
  done
done

echo "== 1000 runs without traces (perturbations.toml with 200 seeds)"
sed -e 's/^seeds = 100/seeds = 200/' -e 's/^name = "perturbations"/name = "perturbations-1000"/' \
    -e "s|^base = \"thesis.toml\"|base = \"$PWD/scenarios/thesis.toml\"|" scenarios/perturbations.toml > "$out/p1000.toml"
timed "1000 runs, 2 threads" "$bin" sweep "$out/p1000.toml" --out "$out/p1000"

if [ "${1:-}" = "--physics" ]; then
  echo "== physics-settings convergence"
  for f in convergence convergence-random convergence-pgs convergence-hold; do
    timed "$f" "$bin" sweep "bench/$f.toml" --out "$out/$f"
  done
  if python3 -c 'import polars' 2>/dev/null; then
    python3 bench/convergence_tables.py det "$out/convergence/runs.parquet"
    python3 bench/convergence_tables.py rand "$out/convergence-random/runs.parquet"
    python3 bench/convergence_tables.py pgs "$out/convergence-pgs/runs.parquet"
    python3 bench/convergence_tables.py hold "$out/convergence-hold/runs.parquet"
  else
    echo "(python3 with polars not found: the tables are in $out/*/runs.parquet)"
  fi
fi
