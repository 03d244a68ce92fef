#!/usr/bin/env python3
"""The controllers' comparison table of docs/controllers/README.md from a sweep folder.

    refspread sweep studies/controllers/impact-timing.toml --out results/controllers-impact-timing
    refspread compare results/controllers-impact-timing --baseline no-rs
    python3 bench/controllers_table.py results/controllers-impact-timing

Reads compare.parquet (medians and paired differences with bootstrap 95 % intervals, exactly
`refspread compare`'s) and runs.parquet (the outcome counts and the runs through the
intermediate timeout) and prints one markdown row per variant: each metric's median, and in
parentheses its paired difference to the baseline with the interval.
"""
import sys

import polars as pl

METRICS = [
    ("peak_tau_ratio", "peak \\|τ\\|/τ_max", 1.0, "{:.2f}"),
    ("peak_tau_jump", "peak torque jump (N m)", 1.0, "{:.1f}"),
    ("peak_feedback_vel_err", "fed-back velocity error (m/s)", 1.0, "{:.3f}"),
    ("peak_feedback_pos_err", "fed-back position error (mm)", 1e3, "{:.1f}"),
    ("max_pad_slip", "pad slip (mm)", 1e3, "{:.2f}"),
]


def main(folder: str) -> None:
    cmp = pl.read_parquet(f"{folder}/compare.parquet")
    runs = pl.read_parquet(f"{folder}/runs.parquet")
    variants = list(dict.fromkeys(runs["variant"].to_list()))
    head = ["variant", "lifted", "through the timeout"] + [m[1] for m in METRICS]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for v in variants:
        r = runs.filter(pl.col("variant") == v)
        lifted = r.filter(pl.col("outcome") == "lifted").height
        timed = r.filter(pl.col("intermediate_timed_out") == 1.0).height
        cells = [f"`{v}`", f"{lifted}/{r.height}", str(timed)]
        for name, _, scale, fmt in METRICS:
            row = cmp.filter((pl.col("variant") == v) & (pl.col("metric") == name))
            if row.height == 0 or row["median"][0] is None:
                cells.append("–")
                continue
            med = fmt.format(row["median"][0] * scale)
            d, lo, hi = row["diff_median"][0], row["diff_lo"][0], row["diff_hi"][0]
            if lo is None or (d == 0 and lo == 0 and hi == 0):
                cells.append(med)
            else:
                f = fmt.replace("{:", "{:+")
                cells.append(
                    f"{med} ({f.format(d * scale)} [{f.format(lo * scale)}, {f.format(hi * scale)}])"
                )
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1])
