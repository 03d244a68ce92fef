"""Markdown tables of the physics-settings convergence studies (bench/README.md).

    python3 bench/convergence_tables.py det  results/convergence/runs.parquet
    python3 bench/convergence_tables.py rand results/convergence-random/runs.parquet
    python3 bench/convergence_tables.py pgs  results/convergence-pgs/runs.parquet
    python3 bench/convergence_tables.py hold results/convergence-hold/runs.parquet
"""
import polars as pl, sys
def tab(path, keys, label):
    a=pl.read_parquet(path)
    g=a.group_by(keys).agg(
      lifted=(pl.col('outcome')=='lifted').sum(), n=pl.len(),
      t_first=pl.col('t_first_impact').mean()*1000,
      final_mm=pl.col('final_box_pos_err').median()*1000,
      peak_post_mm=pl.col('peak_pos_err_post').median()*1000,
      map_energy=pl.col('impact_map_energy_err').median(),
      slip=pl.col('max_pad_slip').median()*1000,
      fmax=pl.col('peak_contact_force').median(),
    ).sort(keys, descending=[k=='timing.control_period' for k in keys])
    print(f"\n{label}\n")
    print("| "+" | ".join(k.split('.')[-1] for k in keys)+" | lifted | mean first impact (ms) | median final box error (mm) | median peak post error (mm) | median impact-map box-velocity error | median pad slip (mm) | median peak contact force (N) |")
    print("|"+"---|"*(len(keys)+7))
    for r in g.iter_rows(named=True):
        ks=" | ".join(("%g"%r[k]) for k in keys)
        print(f"| {ks} | {r['lifted']}/{r['n']} | {r['t_first']:.2f} | {r['final_mm']:.2f} | {r['peak_post_mm']:.2f} | {r['map_energy']:.3f} | {r['slip']:.3f} | {r['fmax']:.0f} |")
def paired(path):
    a=pl.read_parquet(path)
    def sel(s,f):
        return a.filter((pl.col('setup.solver_iterations')==s)&(pl.col('setup.free_solver_iterations')==f)).sort('seed_index')
    print("\n| pair (contact/free substeps) | same outcome | median abs. diff. of final box error (mm) | of peak post error (mm) | of impact-map box-velocity error |")
    print("|---|---|---|---|---|")
    for p,q in [((4,4),(4,1)),((4,4),(4,2)),((4,4),(8,8)),((8,8),(8,1)),((4,1),(8,1))]:
        x=sel(*p); y=sel(*q)
        same=(x['outcome']==y['outcome']).sum()
        both=(x['outcome']=='lifted')&(y['outcome']=='lifted')
        d=lambda c: ((x[c]-y[c]).abs().filter(both)).median()
        print(f"| {p[0]}/{p[1]} vs {q[0]}/{q[1]} | {same}/{len(x)} | {d('final_box_pos_err')*1e3:.3f} | {d('peak_pos_err_post')*1e3:.3f} | {d('impact_map_energy_err'):.3f} |")
which=sys.argv[1]
if which=='det': tab(sys.argv[2], ['timing.control_period','setup.solver_iterations','setup.free_solver_iterations'], 'impact-timing perturbations')
if which=='rand': tab(sys.argv[2], ['setup.solver_iterations','setup.free_solver_iterations'], 'random'); paired(sys.argv[2])
if which=='pgs': tab(sys.argv[2], ['setup.solver_iterations','setup.pgs_iterations'], 'pgs')

def paired_hold(path):
    a=pl.read_parquet(path)
    k='setup.hold_solver_iterations'; h='setup.hold_after'
    print("\n| hold after (s) | held-grasp substeps vs 4 | same outcome | median / max abs. diff. of final box error (mm) | median abs. diff. of pad slip (mm) |")
    print("|---|---|---|---|---|")
    for ha in sorted(set(a[h].to_list())):
        b=a.filter((pl.col(k)==4)&(pl.col(h)==ha)).sort('seed_index')
        for hs in [2,1]:
            x=a.filter((pl.col(k)==hs)&(pl.col(h)==ha)).sort('seed_index')
            both=(x['outcome']=='lifted')&(b['outcome']=='lifted')
            d=lambda c: (x[c]-b[c]).abs().filter(both)
            print(f"| {ha:g} | {hs} | {(x['outcome']==b['outcome']).sum()}/{len(b)} | {d('final_box_pos_err').median()*1e3:.3f} / {d('final_box_pos_err').max()*1e3:.3f} | {d('max_pad_slip').median()*1e3:.4f} |")
if which=='hold': tab(sys.argv[2], ['setup.hold_after','setup.hold_solver_iterations'], 'hold'); paired_hold(sys.argv[2])
