"""The envelope table of docs/envelope.md from a frontier sweep's frontier.parquet.

    python3 bench/envelope_table.py results/envelope/frontier.parquet [baseline]

One row per (scenario file, variant): the searches, how many are bracketed and how many still
hold at the range's end (their value is a lower bound), the median frontier value and its
10-90 % over the searches, the paired median difference to the baseline (default no-rs; pairs
share scenario, configuration, seed and the other axes) with a seeded bootstrap 95 % interval,
and what failed first one tolerance beyond the frontier. Needs python3 with polars and numpy.
"""
import sys

import numpy as np
import polars as pl

path = sys.argv[1]
baseline = sys.argv[2] if len(sys.argv) > 2 else "no-rs"
df = pl.read_parquet(path)
frontier = set(c for c in df.columns if c.startswith("frontier_"))
keys = ["scenario", "config", "seed_index"] + [c for c in df.columns if "." in c and c not in frontier]
variants = list(dict.fromkeys(df["variant"].to_list()))
scenarios = list(dict.fromkeys(df["scenario"].to_list()))


def cell(v, high):
    return ("≥ %.2f" if v >= high - 1e-9 else "%.2f") % v


print("| scenario | criterion | variant | searches | bracketed / hold at the end | frontier: median (10–90 %) | − %s: median [95 %%] | fails first |" % baseline)
print("|---|---|---|---|---|---|---|---|")
rng = np.random.default_rng(0)
for s in scenarios:
    a = df.filter(pl.col("scenario") == s)
    high = a["frontier_high"][0]
    low = a["frontier_low"][0]
    crit = a["frontier_criterion"][0]
    # a search that fails already at low: below the range (drawn as low - tolerance)
    a = a.with_columns(
        v=pl.when(pl.col("frontier_status") == "holds_at_end")
        .then(pl.col("frontier_high"))
        .otherwise(pl.col("frontier_value"))
        .fill_null(low - a["frontier_tolerance"][0])
    )
    base = a.filter(pl.col("variant") == baseline).select(keys + ["v"]).rename({"v": "b"})
    for var in variants:
        x = a.filter(pl.col("variant") == var)
        n = x.height
        br = (x["frontier_status"] == "bracketed").sum()
        he = (x["frontier_status"] == "holds_at_end").sum()
        v = x["v"].to_numpy()
        med, p10, p90 = np.median(v), np.quantile(v, 0.1), np.quantile(v, 0.9)
        if var == baseline:
            diff = "—"
        else:
            j = x.select(keys + ["v"]).join(base, on=keys)
            d = (j["v"] - j["b"]).to_numpy()
            boots = np.median(d[rng.integers(0, len(d), (2000, len(d)))], axis=1)
            lo, hi = np.quantile(boots, [0.025, 0.975])
            diff = "%+.2f [%+.2f, %+.2f]" % (np.median(d), lo, hi)
        ff = x.filter(pl.col("frontier_status") == "bracketed")["frontier_fails_first"].value_counts(sort=True)
        ffs = ", ".join("%s %d" % (r[0], r[1]) for r in ff.iter_rows()) or "—"
        print(
            f"| {s} | {crit} | {var} | {n} | {br} / {he} | {cell(med, high)} ({cell(p10, high)}–{cell(p90, high)}) | {diff} | {ffs} |"
        )
probes = df["frontier_probes"].sum()
print(f"\n{df.height} searches, {probes} runs ({probes / df.height:.2f} per search; bound {df['frontier_cost_bound'].max()})")
