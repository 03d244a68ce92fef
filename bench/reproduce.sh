#!/usr/bin/env bash
# Reproduces the performance figures of bench/README.md and README.md (issue 8) in one go:
#   bench/reproduce.sh            benches, sweep speed-up, 1000-run memory   (~6 min on 2 cores)
#   bench/reproduce.sh --physics  also the three convergence studies        (~+4 min)
#   bench/reproduce.sh --peer     only the side-by-side comparison with the Python peer
#                                 (bench/peer/: MuJoCo + Pinocchio + ProxQP; ~1 min, issue 16)
# Output: the bench reports, wall times and peak RSS of the sweeps, and (with python3 + polars)
# the convergence tables. Scratch results go to results/bench/ (ignored by git).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/refspread/target}"
cargo build --release --quiet
bin="$CARGO_TARGET_DIR/release/refspread"
out=results/bench
rm -rf "$out" && mkdir -p "$out"

# The side-by-side comparison (issue 16): refspread's one 2.0 s `open-loop` lift of the nominal
# thesis setup on 1 thread (`refspread run`: the run's own wall time, the setup's calibration and
# the output files excluded) against the peer's 2.0 s closed-loop run (its `median_wall_s`: set-up
# excluded), interleaved (refspread, peer, refspread, ...) so that both see the same load;
# medians of REFSPREAD_RUNS (7) and PEER_RUNS (5) runs. The peer runs from a scratch copy (it
# writes its generated URDF/XML next to itself); its packages are installed when missing.
if [ "${1:-}" = "--peer" ]; then
  nr=${REFSPREAD_RUNS:-7}; np=${PEER_RUNS:-5}
  if ! python3 -c 'import mujoco, pinocchio, proxsuite, numpy' 2>/dev/null; then
    echo "== pip install -r bench/peer/requirements.txt (the peer's packages)"
    python3 -m pip install --quiet -r bench/peer/requirements.txt
  fi
  rm -rf "$out/peer" && cp -r bench/peer "$out/peer"
  echo "== side by side: refspread open-loop nominal lift ($nr runs) and the peer ($np runs), interleaved"
  echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; $(date -u '+%Y-%m-%d %H:%M UTC'); load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
  python3 -c 'import platform, mujoco, pinocchio, proxsuite, numpy; print("peer: python", platform.python_version(), "mujoco", mujoco.__version__, "pinocchio", pinocchio.__version__, "proxsuite", proxsuite.__version__, "numpy", numpy.__version__)'
  rs=(); py=()
  for ((i = 1; i <= (nr > np ? nr : np); i++)); do
    if [ "$i" -le "$nr" ]; then
      line=$("$bin" run scenarios/thesis.toml --variant open-loop --out "$out/lift")
      rs+=("$(sed -E 's/.*wall ([0-9.]+) s$/\1/' <<<"$line")")
    fi
    if [ "$i" -le "$np" ]; then
      py+=("$(cd "$out/peer" && python3 peer_mujoco.py 1 | tail -1 | python3 -c 'import json, sys; print(json.load(sys.stdin)["median_wall_s"])')")
    fi
  done
  median() { printf '%s\n' "$@" | sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
  r=$(median "${rs[@]}"); p=$(median "${py[@]}")
  echo "refspread open-loop lift, 1 thread: median $(awk -v x="$r" 'BEGIN {printf "%.1f", 1e3 * x}') ms over $nr runs (s: ${rs[*]})"
  echo "peer (MuJoCo + Pinocchio + ProxQP): median $(awk -v x="$p" 'BEGIN {printf "%.1f", 1e3 * x}') ms over $np runs (s: ${py[*]})"
  echo "ratio peer / refspread: $(awk -v r="$r" -v p="$p" 'BEGIN {printf "%.2f", p / r}')x (load average at the end: $(cut -d' ' -f1-3 /proc/loadavg))"
  exit 0
fi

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
