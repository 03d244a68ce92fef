#!/usr/bin/env python3
"""The fault study's table of docs/results.md from a sweep of studies/faults/.

    refspread sweep studies/faults/ --out results/faults
    python3 bench/faults_table.py results/faults [more sweep folders ...]

Several folders (e.g. the same files swept for further controllers) are read as one table: a
run's seeds come from its file and seed index, so runs of the same file pair across folders.

One row per fault file: its swept field, and at each non-zero level the lifted runs of 16 per
variant (in the order of the files' `variants`), then partial-open-loop's median peak
|tau|/tau_max at those levels.
"""
import sys

import polars as pl

runs = pl.concat(
    [pl.read_parquet(f"{d}/runs.parquet") for d in sys.argv[1:]], how="diagonal_relaxed"
)
variants = list(dict.fromkeys(runs["variant"].to_list()))
short = {
    "open-loop": "OL", "partial-open-loop": "POL", "no-rs": "no-rs", "rs-no-intermediate": "RSNI",
    "feedforward": "FF", "qp-rs-interim": "QPRSI", "blend-at-impact": "BAI",
    "jump-aware-qp": "JAQ", "time-invariant-rs": "TIRS",
}
names = " / ".join(short.get(v, v) for v in variants)
print(f"| fault (`studies/faults/`) | level: lifted of 16, {names} | partial-open-loop median peak \\|τ\\|/τ_max at those levels |")
print("|---|---|---|")
for scenario in dict.fromkeys(runs["scenario"].to_list()):
    r = runs.filter(pl.col("scenario") == scenario)
    axes = [c for c in r.columns if "." in c and r[c].n_unique() > 1]
    if len(axes) != 1:
        continue
    axis = axes[0]
    levels = sorted(x for x in set(r[axis].to_list()) if x != 0)
    cells, ratios = [], []
    for lv in levels:
        at = r.filter(pl.col(axis) == lv)
        counts = [at.filter((pl.col("variant") == v) & (pl.col("outcome") == "lifted")).height for v in variants]
        cells.append(f"{lv:g}: " + " / ".join(map(str, counts)))
        pol = at.filter(pl.col("variant") == "partial-open-loop")["peak_tau_ratio"].median()
        ratios.append(f"{pol:.2f}")
    print(f"| `{axis}` | " + " · ".join(cells) + " | " + " / ".join(ratios) + " |")
