#!/usr/bin/env python3
"""How far two sweeps of the same scenario files apart (a physics change: same runs, other
binary) moved: per study, the runs whose outcome changed, and per metric the largest and the
median absolute difference over the runs where both values are finite, with the largest relative
to the metric's median magnitude.

    python3 bench/physics_diff.py BEFORE_DIR AFTER_DIR [STUDY ...]

Each DIR holds one sweep folder per study (`refspread sweep scenarios/STUDY.toml --out DIR/STUDY`);
the runs are matched by run_index. Needs polars.
"""
import math
import sys

import polars as pl

KEYS = ["run_index", "scenario", "config", "seed_index", "seed", "run_seed", "variant"]


def numeric_metrics(df):
    skip = set(KEYS) | {"outcome", "error"}
    return [c for c, t in df.schema.items() if c not in skip and t.is_numeric()]


def study(before_dir, after_dir, name):
    a = pl.read_parquet(f"{before_dir}/{name}/runs.parquet").sort("run_index")
    b = pl.read_parquet(f"{after_dir}/{name}/runs.parquet").sort("run_index")
    assert a["run_index"].to_list() == b["run_index"].to_list(), f"{name}: other runs"
    for k in KEYS:
        if k in a.columns:
            assert a[k].to_list() == b[k].to_list(), f"{name}: {k} differs: not the same runs"
    changed = [
        (i, v, x, y)
        for i, v, x, y in zip(a["run_index"], a["variant"], a["outcome"], b["outcome"])
        if x != y
    ]
    print(f"## {name}: {a.height} runs, outcome changed in {len(changed)}")
    for i, v, x, y in changed:
        print(f"   run {i} ({v}): {x} -> {y}")
    rows = []
    for c in numeric_metrics(a):
        x, y = a[c].cast(pl.Float64).to_list(), b[c].cast(pl.Float64).to_list()
        pairs = [
            (p, q)
            for p, q in zip(x, y)
            if p is not None and q is not None and math.isfinite(p) and math.isfinite(q)
        ]
        if not pairs:
            continue
        d = sorted(abs(p - q) for p, q in pairs)
        mags = sorted(abs(p) for p, _ in pairs)
        scale = mags[len(mags) // 2]
        rows.append((c, d[-1], d[len(d) // 2], d[-1] / scale if scale > 0 else float("nan"), len(pairs)))
    rows.sort(key=lambda r: -r[3] if math.isfinite(r[3]) else 0)
    print(f"   {'metric':40s} {'max |d|':>11s} {'median |d|':>11s} {'max |d| / median |x|':>21s}  runs")
    for c, mx, med, rel, n in rows:
        print(f"   {c:40s} {mx:11.3e} {med:11.3e} {rel:21.3e}  {n}")
    return len(changed)


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        sys.exit(2)
    before, after, names = sys.argv[1], sys.argv[2], sys.argv[3:]
    if not names:
        names = ["ci", "thesis", "box-mass", "impact-timing", "perturbations", "skin", "direction-task"]
    total = sum(study(before, after, n) for n in names)
    print(f"outcomes changed: {total}")


if __name__ == "__main__":
    main()
