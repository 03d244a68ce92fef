"""The envelope tables of docs/envelope.md.

    python3 bench/envelope_table.py search results/envelope/frontier.parquet [by]
    python3 bench/envelope_table.py grid results/envelope-grid/runs.parquet [by]

`search`: one row per (scenario file, variant) of a frontier sweep: the searches, how many are
bracketed / still hold at the range's end (their value is a lower bound) / fail at its start,
the median frontier value and its 10-90 % over the searches, the paired median difference to
no-rs (pairs share scenario, configuration, seed and the other axes) with a seeded bootstrap
95 % interval, and what failed first one tolerance beyond the frontier.
`grid`: the same from a plain sweep over `ante.impact_speed_scale`, for each of the criteria
lifted / lifted-off-limits / lifted-without-timeout: per (scenario, other axes, configuration,
seed, variant) the highest grid speed up to which every grid speed passes (0 when the lowest
fails), and how many of those series pass again after a failure (the criterion flips more than
once, which a bisection does not see). `by` (an axis column) splits the rows by its values.
Needs python3 with polars and numpy.
"""
import sys

import numpy as np
import polars as pl

BASE = "no-rs"
AXIS = "ante.impact_speed_scale"
mode, path = sys.argv[1], sys.argv[2]
by = sys.argv[3] if len(sys.argv) > 3 else None
df = pl.read_parquet(path)
rng = np.random.default_rng(0)


def cell(v, high, low):
    if v < low:
        return "< %.2f" % low
    return ("≥ %.2f" if v >= high - 1e-9 else "%.2f") % v


def paired(x, base, keys):
    j = x.select(keys + ["v"]).join(base.select(keys + ["v"]).rename({"v": "b"}), on=keys)
    d = (j["v"] - j["b"]).to_numpy()
    boots = np.median(d[rng.integers(0, len(d), (2000, len(d)))], axis=1)
    lo, hi = np.quantile(boots, [0.025, 0.975])
    return "%+.2f [%+.2f, %+.2f]" % (np.median(d), lo, hi)


def groups(a):
    out = [(s, None) for s in dict.fromkeys(a["scenario"].to_list())]
    if by:
        out = [(s, b) for s, _ in out for b in sorted(set(a[by].to_list()))]
    return out


def pick(a, s, b):
    a = a.filter(pl.col("scenario") == s)
    return a.filter(pl.col(by) == b) if by else a


def header(cols):
    head = ["scenario"] + ([by] if by else []) + cols
    print("| " + " | ".join(head) + " |")
    print("|---" * len(head) + "|")


variants = list(dict.fromkeys(df["variant"].to_list()))
if mode == "search":
    frontier = set(c for c in df.columns if c.startswith("frontier_"))
    keys = ["scenario", "config", "seed_index"] + [c for c in df.columns if "." in c and c not in frontier and c != AXIS]
    header(["criterion", "variant", "searches", "bracketed / at the end / at the start",
            "frontier: median (10–90 %)", f"− {BASE}: median [95 %]", "fails first"])
    for s, b in groups(df):
        a = pick(df, s, b)
        high, low, tol = a["frontier_high"][0], a["frontier_low"][0], a["frontier_tolerance"][0]
        crit = a["frontier_criterion"][0]
        # at the end: the bound high; at the start: below the range (low - tolerance)
        a = a.with_columns(
            v=pl.when(pl.col("frontier_status") == "holds_at_end")
            .then(pl.col("frontier_high"))
            .otherwise(pl.col("frontier_value"))
            .fill_null(low - tol)
        )
        base = a.filter(pl.col("variant") == BASE)
        for var in variants:
            x = a.filter(pl.col("variant") == var)
            st = x["frontier_status"]
            counts = " / ".join(str((st == k).sum()) for k in ["bracketed", "holds_at_end", "fails_at_start"])
            v = x["v"].to_numpy()
            q = [cell(np.quantile(v, p), high, low) for p in (0.5, 0.1, 0.9)]
            diff = "—" if var == BASE else paired(x, base, keys)
            ff = x.filter(st == "bracketed")["frontier_fails_first"].value_counts(sort=True)
            ffs = ", ".join("%s %d" % (r[0], r[1]) for r in ff.iter_rows()) or "—"
            print(f"| {s} |" + (f" {b:g} |" if by else "") +
                  f" {crit} | {var} | {x.height} | {counts} | {q[0]} ({q[1]}–{q[2]}) | {diff} | {ffs} |")
    probes = df["frontier_probes"].sum()
    print(f"\n{df.height} searches, {probes} runs ({probes / df.height:.2f} per search; "
          f"bound {df['frontier_cost_bound'].max()})")
elif mode == "grid":
    keys = ["scenario", "config", "seed_index"] + [c for c in df.columns if "." in c and c != AXIS]
    timed_out = pl.col("intermediate_timed_out").fill_nan(0).fill_null(0) == 1
    lifted = pl.col("outcome") == "lifted"
    crits = {
        "lifted": lifted,
        "lifted-off-limits": lifted & (pl.col("saturated_steps") == 0),
        "lifted-without-timeout": lifted & ~timed_out,
    }
    speeds = sorted(set(df[AXIS].to_list()))
    header(["criterion", "variant", "series", "highest speed with every speed up to it passing: "
            "median (10–90 %)", f"− {BASE}: median [95 %]", "pass again after a failure",
            "outcomes that failed"])
    for s, b in groups(df):
        a0 = pick(df, s, b)
        for crit, ok in crits.items():
            a = a0.with_columns(ok=ok).sort(AXIS)
            series = a.group_by(keys + ["variant"], maintain_order=True).agg(
                pl.col("ok"), pl.col("outcome").filter(~pl.col("ok")).alias("failed"))
            def upto(h):
                first = next((i for i, x in enumerate(h) if not x), None)
                return speeds[-1] if first is None else (speeds[first - 1] if first else 0.0)
            series = series.with_columns(
                v=pl.col("ok").map_elements(upto, return_dtype=pl.Float64),
                again=pl.col("ok").map_elements(
                    lambda h: any(h[next((i for i, x in enumerate(h) if not x), len(h)):]),
                    return_dtype=pl.Boolean),
            )
            base = series.filter(pl.col("variant") == BASE)
            for var in variants:
                x = series.filter(pl.col("variant") == var)
                v = x["v"].to_numpy()
                q = [cell(np.quantile(v, p), speeds[-1], speeds[0]) for p in (0.5, 0.1, 0.9)]
                diff = "—" if var == BASE else paired(x, base, keys)
                failed = sorted(set(o for l in x["failed"].to_list() for o in l))
                print(f"| {s} |" + (f" {b:g} |" if by else "") +
                      f" {crit} | {var} | {x.height} | {q[0]} ({q[1]}–{q[2]}) | {diff} |"
                      f" {x['again'].sum()} | {', '.join(failed) or '—'} |")
    print(f"\n{df.height} runs at the speeds {speeds}")
