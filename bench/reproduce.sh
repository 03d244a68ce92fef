#!/usr/bin/env bash
# Reproduces the performance figures of bench/README.md and README.md in one go:
#   bench/reproduce.sh            benches, sweep speed-up, 1000-run memory   (~6 min on 2 cores)
#   bench/reproduce.sh --physics  also the three convergence studies        (~+4 min)
#   bench/reproduce.sh --peer     only the side-by-side comparison with the Python peer
#                                 (bench/peer/: MuJoCo + Pinocchio + ProxQP; ~1.5 min)
#   bench/reproduce.sh --two-cores  only the 64-run sweep on 1 and 2 threads, PAIRS (7) interleaved
#                                 pairs, tables compared (~2.5 min)
#   bench/reproduce.sh --against REV  only the performance targets against the build of git
#                                 revision REV, interleaved in one call (~6 min + two builds)
# Output: the bench reports, wall times and peak RSS of the sweeps, and (with python3 + polars)
# the convergence tables. Scratch results go to results/bench/ (ignored by git).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/refspread/target}"
cargo build --release --quiet
bin="$CARGO_TARGET_DIR/release/refspread"
out=results/bench
rm -rf "$out" && mkdir -p "$out"

# The CPU model, core count, time and load, printed before a side-by-side measurement.
machine() { echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; $(date -u '+%Y-%m-%d %H:%M UTC'); load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"; }
# Median and minimum of the numbers given as arguments.
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
minimum() { printf '%s\n' "$@" | sort -g | head -1; }
# The lift bench's executable of the tree in $1, built in the target folder $2.
lift_bench() {
  (cd "$1" && CARGO_TARGET_DIR="$2" cargo bench --bench lift --no-run 2>&1) \
    | sed -n 's/.*Executable bench\/lift.rs (\(.*\))/\1/p'
}
# The peer's packages (installed when missing) and a scratch copy of it in $out/peer (it writes
# its generated URDF/XML next to itself).
peer_ready() {
  if ! python3 -c 'import mujoco, pinocchio, proxsuite, numpy' 2>/dev/null; then
    echo "== pip install -r bench/peer/requirements.txt (the peer's packages)"
    python3 -m pip install --quiet -r bench/peer/requirements.txt
  fi
  rm -rf "$out/peer" && cp -r bench/peer "$out/peer"
}

# The side-by-side comparison: refspread's one 2.0 s `open-loop` lift of the nominal
# thesis setup on 1 thread (`refspread run`: the run's own wall time, the setup's calibration and
# the output files excluded) against the peer's 2.0 s closed-loop run (its `median_wall_s`: set-up
# excluded), interleaved (refspread, peer, refspread, ...) so that both see the same load;
# medians of REFSPREAD_RUNS (21) and PEER_RUNS (15) runs, and the ratio of the two minima (the
# estimate least moved by this VM's steal time: noise only ever adds time; Chen & Revels 2016,
# "Robust benchmarking in noisy environments"). PEER_SUBSTEPS=2 runs the peer's MuJoCo at
# 2 x 0.5 ms per control step (refspread's plant takes 1.66 rapier substeps per step on average).
# The peer runs from a scratch copy (it writes its generated URDF/XML next to itself); its
# packages are installed when missing.
if [ "${1:-}" = "--peer" ]; then
  nr=${REFSPREAD_RUNS:-21}; np=${PEER_RUNS:-15}; ns=${PEER_SUBSTEPS:-1}
  peer_ready
  echo "== side by side: refspread open-loop nominal lift ($nr runs) and the peer ($np runs, $ns MuJoCo substep(s) per control step), interleaved"
  machine
  python3 -c 'import platform, mujoco, pinocchio, proxsuite, numpy; print("peer: python", platform.python_version(), "mujoco", mujoco.__version__, "pinocchio", pinocchio.__version__, "proxsuite", proxsuite.__version__, "numpy", numpy.__version__)'
  rs=(); py=()
  for ((i = 1; i <= (nr > np ? nr : np); i++)); do
    if [ "$i" -le "$nr" ]; then
      line=$("$bin" run scenarios/thesis.toml --variant open-loop --out "$out/lift")
      rs+=("$(sed -E 's/.*wall ([0-9.]+) s$/\1/' <<<"$line")")
    fi
    if [ "$i" -le "$np" ]; then
      py+=("$(cd "$out/peer" && python3 peer_mujoco.py 1 --substeps "$ns" | tail -1 | python3 -c 'import json, sys; print(json.load(sys.stdin)["median_wall_s"])')")
    fi
  done
  r=$(median "${rs[@]}"); p=$(median "${py[@]}")
  rmin=$(minimum "${rs[@]}"); pmin=$(minimum "${py[@]}")
  echo "refspread open-loop lift, 1 thread: median $(awk -v x="$r" 'BEGIN {printf "%.1f", 1e3 * x}') ms over $nr runs (s: ${rs[*]})"
  echo "peer (MuJoCo + Pinocchio + ProxQP): median $(awk -v x="$p" 'BEGIN {printf "%.1f", 1e3 * x}') ms over $np runs (s: ${py[*]})"
  echo "ratio peer / refspread: $(awk -v r="$r" -v p="$p" 'BEGIN {printf "%.2f", p / r}')x by the medians, $(awk -v r="$rmin" -v p="$pmin" 'BEGIN {printf "%.2f", p / r}')x by the minima ($(awk -v x="$pmin" 'BEGIN {printf "%.1f", 1e3 * x}') / $(awk -v x="$rmin" 'BEGIN {printf "%.1f", 1e3 * x}') ms) (load average at the end: $(cut -d' ' -f1-3 /proc/loadavg))"
  exit 0
fi

# The performance targets against an older build, in one call (A B A B ...): the lift bench as
# a whole process (5 pairs; of it the open-loop lift's plant, per control step) with the peer's
# MuJoCo step in the same rounds (`peer_mujoco.py 3`, its per_step_us.physics), the 500-run
# `perturbations.toml` sweep on 2 threads (3 pairs), and this build's 64-run sweep on 1 and 2
# threads (5 pairs, runs.parquet compared). REV is checked out in a scratch worktree and built
# in REV_TARGET_DIR (default: a folder of its own next to CARGO_TARGET_DIR). Medians and minima
# of the pairs; ratios old / new.
if [ "${1:-}" = "--against" ]; then
  rev=${2:?usage: bench/reproduce.sh --against REV}
  sha=$(git rev-parse --verify --quiet "$rev^{commit}") || { echo "bench/reproduce.sh --against: '$rev' is not a commit of this repository" >&2; exit 2; }
  old_target="${REV_TARGET_DIR:-$CARGO_TARGET_DIR-${sha:0:7}}"
  tree="$out/tree-${sha:0:7}"
  git worktree prune # a scratch tree left by an interrupted call
  git worktree add --detach "$tree" "$sha" >/dev/null
  trap 'git worktree remove --force "$tree"' EXIT
  echo "== building ${sha:0:7} in $old_target"
  (cd "$tree" && CARGO_TARGET_DIR="$old_target" cargo build --release --quiet)
  old_bin="$old_target/release/refspread"
  old_lift=$(lift_bench "$tree" "$old_target"); new_lift=$(lift_bench . "$CARGO_TARGET_DIR")
  [ -x "$old_lift" ] && [ -x "$new_lift" ] || { echo "no lift bench executable" >&2; exit 1; }
  peer_ready
  echo "== the performance targets: ${sha:0:7} (old) against this tree (new), interleaved"
  machine
  wall() { local s e; s=$(date +%s.%N); "$@" >"$out/last.log" 2>&1 || { echo "FAILED: $*" >&2; tail -20 "$out/last.log" >&2; exit 1; }; e=$(date +%s.%N); awk -v a="$s" -v b="$e" 'BEGIN {printf "%.3f", b - a}'; }
  plant_ms() { sed -n -E 's/^open-loop .*plant +([0-9.]+) ms.*/\1/p' "$out/last.log" | head -1; }
  lo=(); ln=(); po=(); pn=(); mj=()
  for i in 1 2 3 4 5; do
    lo+=("$(wall "$old_lift")"); po+=("$(plant_ms)")
    ln+=("$(wall "$new_lift")"); pn+=("$(plant_ms)")
    mj+=("$(cd "$out/peer" && python3 peer_mujoco.py 3 | tail -1 | python3 -c 'import json, sys; print(json.load(sys.stdin)["per_step_us"]["physics"])')")
    echo "pair $i: lift bench old ${lo[-1]} s (plant ${po[-1]} ms), new ${ln[-1]} s (plant ${pn[-1]} ms); MuJoCo ${mj[-1]} us per step"
  done
  ratio() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.3f", a / b}'; }
  m=$(median "${mj[@]}")
  us() { awk -v x="$1" 'BEGIN {printf "%.1f", x / 2}'; } # ms per 2000 steps -> us per step
  echo "lift bench, whole process: old median $(median "${lo[@]}") s, new $(median "${ln[@]}") s: $(ratio "$(median "${lo[@]}")" "$(median "${ln[@]}")")x (minima $(ratio "$(minimum "${lo[@]}")" "$(minimum "${ln[@]}")")x; target 1.4x)"
  echo "plant per control step: old $(us "$(median "${po[@]}")") us, new $(us "$(median "${pn[@]}")") us; MuJoCo's step $m us: old $(ratio "$(us "$(median "${po[@]}")")" "$m")x, new $(ratio "$(us "$(median "${pn[@]}")")" "$m")x MuJoCo's (target <= 1.5x)"
  so=(); sn=()
  for i in 1 2 3; do
    rm -rf "$out/sweep-old" "$out/sweep-new"
    so+=("$(wall "$old_bin" sweep scenarios/perturbations.toml --threads 2 --out "$out/sweep-old")")
    sn+=("$(wall "$bin" sweep scenarios/perturbations.toml --threads 2 --out "$out/sweep-new")")
    echo "pair $i: sweep perturbations.toml --threads 2: old ${so[-1]} s, new ${sn[-1]} s"
  done
  echo "500-run sweep: old median $(median "${so[@]}") s, new $(median "${sn[@]}") s: $(ratio "$(median "${so[@]}")" "$(median "${sn[@]}")")x (minima $(ratio "$(minimum "${so[@]}")" "$(minimum "${sn[@]}")")x; target 1.6x)"
  r=()
  for i in 1 2 3 4 5; do
    rm -rf "$out/t1" "$out/t2"
    a=$(wall "$bin" sweep bench/perturbed-64.toml --threads 1 --out "$out/t1")
    b=$(wall "$bin" sweep bench/perturbed-64.toml --threads 2 --out "$out/t2")
    cmp -s "$out/t1/runs.parquet" "$out/t2/runs.parquet" || { echo "pair $i: runs.parquet DIFFERS between 1 and 2 threads" >&2; exit 1; }
    r+=("$(ratio "$a" "$b")")
    echo "pair $i: 64-run sweep, 1 thread $a s, 2 threads $b s: ${r[-1]}x; runs.parquet identical"
  done
  echo "two threads: median of the pairs $(median "${r[@]}")x (target 1.9x) (load average at the end: $(cut -d' ' -f1-3 /proc/loadavg))"
  exit 0
fi

# The two-core speed-up: `sweep bench/perturbed-64.toml` (16 seeds x 4 variants, one
# setup) on --threads 1 and --threads 2, PAIRS (7) pairs interleaved, each pair's runs.parquet
# compared with cmp. Per pair: both walls and their ratio; then the ratios of the medians and of
# the minima (see --peer). With python3 + polars it also splits the loss: the runs' own walls
# (timing.parquet's wall_ms, median) on 1 and 2 threads say how much slower a run is while the
# other core works too (shared L3, the VM), and Σ wall_ms / 2 against the 2-thread wall says what
# the scheduling loses (the serial calibration, the tail, start-up and writing).
if [ "${1:-}" = "--two-cores" ]; then
  pairs=${PAIRS:-7}
  echo "== two cores: sweep bench/perturbed-64.toml, --threads 1 and 2, $pairs interleaved pairs"
  machine
  w1=(); w2=()
  for ((i = 1; i <= pairs; i++)); do
    for t in 1 2; do
      s=$(date +%s.%N)
      "$bin" sweep bench/perturbed-64.toml --threads "$t" --out "$out/two-$t-$i" >"$out/two-$t-$i.log" 2>&1 \
        || { echo "sweep --threads $t FAILED; its output:" >&2; tail -20 "$out/two-$t-$i.log" >&2; exit 1; }
      e=$(date +%s.%N)
      w=$(awk -v s="$s" -v e="$e" 'BEGIN {printf "%.3f", e - s}')
      if [ "$t" = 1 ]; then w1+=("$w"); else w2+=("$w"); fi
    done
    if cmp -s "$out/two-1-$i/runs.parquet" "$out/two-2-$i/runs.parquet"; then same=identical; else same=DIFFERENT; fi
    echo "pair $i: 1 thread ${w1[-1]} s, 2 threads ${w2[-1]} s, $(awk -v a="${w1[-1]}" -v b="${w2[-1]}" 'BEGIN {printf "%.2f", a / b}')x; runs.parquet $same"
    [ "$same" = identical ] || exit 1
  done
  m1=$(median "${w1[@]}"); m2=$(median "${w2[@]}")
  n1=$(minimum "${w1[@]}"); n2=$(minimum "${w2[@]}")
  echo "medians: 1 thread $m1 s, 2 threads $m2 s: $(awk -v a="$m1" -v b="$m2" 'BEGIN {printf "%.2f", a / b}')x; minima: $n1 s, $n2 s: $(awk -v a="$n1" -v b="$n2" 'BEGIN {printf "%.2f", a / b}')x (load average at the end: $(cut -d' ' -f1-3 /proc/loadavg))"
  if python3 -c 'import polars' 2>/dev/null; then
    python3 - "$out" "$pairs" <<'PY'
import sys, statistics, polars as pl
out, pairs = sys.argv[1], int(sys.argv[2])
run1, run2, sched = [], [], []
for i in range(1, pairs + 1):
    a = pl.read_parquet(f"{out}/two-1-{i}/timing.parquet")["wall_ms"]
    b = pl.read_parquet(f"{out}/two-2-{i}/timing.parquet")["wall_ms"]
    run1.append(a.median()); run2.append(b.median()); sched.append(b.sum() / 2e3)
m1, m2 = statistics.median(run1), statistics.median(run2)
print(f"a run's own wall (median of the pairs' medians): {m1:.1f} ms on 1 thread, {m2:.1f} ms with both "
      f"cores busy ({m2 / m1:.3f}x); sum of the 2-thread runs' walls / 2: {statistics.median(sched):.2f} s")
PY
  else
    echo "(python3 with polars not found: the runs' own walls are in $out/two-*/timing.parquet)"
  fi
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
