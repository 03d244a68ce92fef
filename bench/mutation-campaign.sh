#!/usr/bin/env bash
# The long bad-input campaign (docs/reliability.md, "Bad input"): seeded mutations of every
# shipped scenario file through the suite's own test (tests/reliability_mutation.rs), with the
# first run of every accepted mutant (or of a sample) in the closed loop.
#   bench/mutation-campaign.sh                 10 000 mutants, the first run of every accepted one
#   MUTATIONS=50000 RUNS=200 SEED=7 bench/mutation-campaign.sh
# Prints the machine and the campaign's figures; exits non-zero on any panic, hang, rejection
# without file, line and field, or failed first run. Runs from a fresh clone (cargo builds).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/refspread/target}"
echo "machine: $(sed -n 's/^model name\s*: //p' /proc/cpuinfo | head -1), $(nproc) cores; $(date -u '+%Y-%m-%d %H:%M UTC'); load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
start=$(date +%s)
REFSPREAD_MUTATIONS="${MUTATIONS:-10000}" \
REFSPREAD_MUTATION_SEED="${SEED:-2026}" \
REFSPREAD_MUTATION_RUNS="${RUNS:-all}" \
  cargo test --release --quiet --test reliability_mutation -- --nocapture 2>&1 |
  grep -v '^running\|^test result\|^$'
echo "wall time (build included): $(( $(date +%s) - start )) s"
