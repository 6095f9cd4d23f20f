#!/usr/bin/env python3
"""Intruders against the mass ratio: the temperature ratio T0/T and D0* = D0/D0_ref of an
intruder in the homogeneous cooling state, from theory (`haff theory --intruder`: the
Maxwellian approximation and first Sonine, and the converged Boltzmann-Lorentz solution of the
prescribed Maxwellian bath's equation; with --bath hcs that with the gas's Sonine HCS) and from
DSMC of the same equation (`haff run` with `[dsmc.intruder]`, analysed by `haff-analyze --format
json`), on one figure per quantity (docs/kinetic_theory.md §8; README "Intruders").

Grid: mass ratio M on a log grid from 1/16 to 16, size ratios and restitutions from the
options (alpha0 = alpha unless --alpha0 is given). Each DSMC point is one scene (spheres or
disks, N intruders in 20 replicas: in a Maxwellian bath, or with --bath hcs as tracers in the
gas engine's gas of --gas-particles); the fit starts after six relaxation times
of the intruder's velocity (first Sonine, at least tau 10) and the run lasts four times that,
so that haff-analyze has two windows of D(t) for its plateau test (a heavy intruder stays
correlated for ~ M collision times: a window started too early measures a D(t) still rising).

Usage: python3 scripts/intruder_study.py --out DIR [--dim 3] [--size-ratio 1,2]
           [--alpha 0.7,0.9] [--alpha0 A] [--particles 100000] [--terms 10] [--no-dsmc]
           [--bath maxwellian|hcs] [--gas-particles 50000] [--seed 22100]
           [--haff target/release/haff] [--analyze target/release/haff-analyze]
The seed of the k-th point (k = 1, 2, ...) is SEED + k.
Writes DIR/intruder_study.json (every number, with the command that produced it),
DIR/intruder_temperature_ratio.png, DIR/intruder_d0_star.png and a markdown table on stdout.
"""

import argparse
import json
import math
import os
import subprocess
import sys

MASS_RATIOS = [1 / 16, 1 / 8, 1 / 4, 1 / 2, 1, 2, 4, 8, 16]

# Longest fit start of a DSMC point (tau); the run lasts four times it.
MAX_FIT_FROM_TAU = 60.0


def fail(message):
    print(f"intruder_study.py: error: {message}", file=sys.stderr)
    sys.exit(1)


def numbers(text, name):
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        fail(f"--{name} {text!r}: allowed: comma-separated numbers")
    if not values:
        fail(f"--{name}: no values")
    return values


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"{' '.join(cmd)} failed: {r.stderr[-2000:]}")
    return r.stdout


def theory(args, dim, mass_ratio, size_ratio, alphas, alpha0):
    spec = f"mass_ratio={mass_ratio!r},size_ratio={size_ratio!r}"
    if alpha0 is not None:
        spec += f",alpha0={alpha0!r}"
    cmd = [args.haff, "theory", "--dim", str(dim), "--alpha", ",".join(repr(a) for a in alphas),
           "--intruder", spec, "--converged", "--terms", str(args.terms), "--format", "json"]
    return json.loads(run(cmd)), cmd


def relaxation_tau(row):
    """Six relaxation times of the intruder's velocity in tau: 1/(2 (nu_D - zeta/2)) each."""
    rate = 2.0 * (row["collision_frequency"] - 0.5 * row["zeta_star"])
    return 6.0 / rate if rate > 0 else math.inf


SCENE = """format_version = 2
kind = "dsmc"
seed = {seed}
[dsmc]
dim = {dim}
method = "msd"
alpha = {alpha!r}
bath = "{bath}"
n_particles = {n}
replicas = 20
run = {{ tau = {tau_end!r} }}
sampling = {{ every_tau = {every!r} }}
fit_from_tau = {fit_from!r}
[dsmc.intruder]
mass_ratio = {mass_ratio!r}
size_ratio = {size_ratio!r}
alpha0 = {alpha0!r}
{count}[output]
dir = "{out}"
"""


def dsmc(args, dim, mass_ratio, size_ratio, alpha, alpha0, fit_from, seed):
    name = f"d{dim}_{args.bath}_M{mass_ratio:g}_w{size_ratio:g}_a{alpha:g}_a0{alpha0:g}_s{seed}"
    base = os.path.join(args.out, "runs", name)
    cfg = base + ".toml"
    js = base + ".json"
    tau_end = 4.0 * fit_from
    os.makedirs(os.path.dirname(cfg), exist_ok=True)
    with open(cfg, "w") as f:
        # Gas engine: n_particles is the gas, the intruders are `count` tracers besides it.
        hcs = args.bath == "hcs"
        f.write(SCENE.format(seed=seed, dim=dim, alpha=alpha, bath=args.bath,
                             n=args.gas_particles if hcs else args.particles, tau_end=tau_end,
                             every=tau_end / 400.0, fit_from=fit_from, mass_ratio=mass_ratio,
                             size_ratio=size_ratio, alpha0=alpha0, out=base,
                             count=f"count = {args.particles}\n" if hcs else ""))
    if not os.path.exists(js):
        run([args.haff, "run", cfg, "--force"])
        run([args.analyze, base, "--format", "json", "-o", js, "--force"])
    with open(js) as f:
        report = json.load(f)
    g = report["groups"][0]
    i = g.get("intruder") or {}
    d = i.get("d0_star") or {}
    return {
        "config": cfg,
        "fit_from_tau": fit_from,
        "tau_end": tau_end,
        "status": (g.get("d_star") or {}).get("status"),
        "d0_star": d.get("value"),
        "d0_star_std_error": d.get("std_error"),
        "temperature_ratio": i.get("temperature_ratio"),
        "deviation_std_errors": (i.get("converged") or {}).get("deviation_std_errors"),
    }


def figure(points, key_theory, key_dsmc, ylabel, path, log_y):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    series = {}
    for p in points:
        series.setdefault((p["size_ratio"], p["alpha"]), []).append(p)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, ((w, a), ps) in enumerate(sorted(series.items())):
        c = colours[k % len(colours)]
        ps.sort(key=lambda p: p["mass_ratio"])
        m = [p["mass_ratio"] for p in ps]
        val = lambda x: math.nan if x is None else x
        ax.plot(m, [val(p["theory"]["converged_" + key_theory]) for p in ps], "-", color=c,
                label=f"omega = {w:g}, alpha = {a:g}: converged")
        ax.plot(m, [val(p["theory"]["first_" + key_theory]) for p in ps], ":", color=c,
                label="  Maxwellian / first Sonine")
        if all("second_" + key_theory in p["theory"] for p in ps):
            ax.plot(m, [val(p["theory"]["second_" + key_theory]) for p in ps], "--", color=c,
                    lw=0.8, label="  second Sonine (§8.11)")
        dm = [p for p in ps if p.get("dsmc") and p["dsmc"].get(key_dsmc) is not None]
        if dm:
            err = [p["dsmc"].get(key_dsmc + "_std_error") or 0.0 for p in dm]
            ax.errorbar([p["mass_ratio"] for p in dm], [p["dsmc"][key_dsmc] for p in dm],
                        yerr=err, fmt="o", color=c, ms=4, label="  DSMC")
    ax.set_xscale("log", base=2)
    if log_y:
        ax.set_yscale("log")
    ax.set_xlabel("mass ratio m0/m")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True)
    p.add_argument("--dim", type=int, default=3, choices=[2, 3])
    p.add_argument("--size-ratio", default="1,2")
    p.add_argument("--alpha", default="0.7,0.9")
    p.add_argument("--alpha0", type=float, default=None)
    p.add_argument("--particles", type=int, default=100000)
    p.add_argument("--terms", type=int, default=10)
    p.add_argument("--no-dsmc", action="store_true")
    p.add_argument("--bath", default="maxwellian", choices=["maxwellian", "hcs"])
    p.add_argument("--gas-particles", type=int, default=50000)
    p.add_argument("--seed", type=int, default=22100)
    p.add_argument("--haff", default="target/release/haff")
    p.add_argument("--analyze", default="target/release/haff-analyze")
    args = p.parse_args()
    sizes = numbers(args.size_ratio, "size-ratio")
    alphas = numbers(args.alpha, "alpha")
    for b in (args.haff, args.analyze):
        if not os.path.isfile(b):
            fail(f"{b}: not found (cargo build --release)")
    os.makedirs(args.out, exist_ok=True)
    points, commands = [], []
    seed = args.seed
    # The converged theory of the equation the DSMC solves.
    model = {"maxwellian": "prescribed_maxwellian_bath", "hcs": "sonine_hcs_gas"}[args.bath]
    for w in sizes:
        for m in MASS_RATIOS:
            report, cmd = theory(args, args.dim, m, w, alphas, args.alpha0)
            commands.append(" ".join(cmd))
            for row in report["rows"]:
                conv = {c["gas"]: c for c in row["converged"]}
                point = {
                    "mass_ratio": m, "size_ratio": w, "alpha": row["alpha"], "alpha0": row["alpha0"],
                    "heavy_intruder_beta": row["heavy_intruder_beta"],
                    "theory": {
                        "first_temperature_ratio": row["temperature_ratio"],
                        "first_d0_star": row["d0_star_first_sonine"],
                        # The DSMC's equation: a Maxwellian bath cooling with (E 14), or the
                        # gas's Sonine HCS (--bath hcs).
                        "converged_model": model,
                        "converged_temperature_ratio": conv[model]["temperature_ratio"],
                        "converged_d0_star": conv[model]["d0_star"],
                        "converged_spread": conv[model]["spread_last_terms"],
                        "converged_first_sonine_gas_d0_star": conv["first_sonine_gas"]["d0_star"],
                        # haff's second Sonine approximation (docs/kinetic_theory.md §8.11).
                        "second_temperature_ratio": row["second_sonine"]["temperature_ratio"],
                        "second_d0_star": row["second_sonine"]["d0_star"],
                    },
                }
                if not args.no_dsmc:
                    seed += 1
                    settle = relaxation_tau(row)
                    if not math.isfinite(settle) or settle > MAX_FIT_FROM_TAU:
                        # nu_D <= zeta/2: the intruder's velocity does not relax faster than the
                        # gas cools (beyond the heavy-intruder crossover), so its reduced MSD
                        # never becomes linear within a run of this study.
                        point["dsmc"] = {"not_run": (
                            f"six velocity relaxation times of the intruder exceed tau "
                            f"{MAX_FIT_FROM_TAU:g} (first Sonine: nu_D - zeta/2 = "
                            f"{row['collision_frequency'] - 0.5 * row['zeta_star']:.4f} nu0)")}
                    else:
                        fit_from = max(10.0, math.ceil(settle))
                        point["dsmc"] = dsmc(args, args.dim, m, w, row["alpha"], row["alpha0"],
                                             fit_from, seed)
                points.append(point)
                print(f"intruder_study.py: M = {m:g}, omega = {w:g}, alpha = {row['alpha']:g} done",
                      file=sys.stderr)
    figure(points, "temperature_ratio", "temperature_ratio", "T0/T",
           os.path.join(args.out, "intruder_temperature_ratio.png"), log_y=True)
    figure(points, "d0_star", "d0_star", "D0* = D0/D0_ref",
           os.path.join(args.out, "intruder_d0_star.png"), log_y=True)
    with open(os.path.join(args.out, "intruder_study.json"), "w") as f:
        json.dump({"dim": args.dim, "bath": args.bath, "seed": args.seed,
                   "commands": commands, "points": points,
                   "note": "converged: the equation the DSMC solves (bath maxwellian: a Maxwellian "
                           "bath cooling with (E 14); bath hcs: the gas's Sonine HCS, "
                           "sonine_hcs_gas); first: the Maxwellian approximation and first Sonine "
                           "of a gas cooling at (1 - alpha^2)/d"},
                  f, indent=1)
    print("| M | omega | alpha | beta | T0/T Maxwellian | T0/T converged | T0/T DSMC | D0* first Sonine | "
          "D0* converged | D0* DSMC (verdict) | DSMC - theory of its equation (se) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for pt in points:
        t = pt["theory"]
        d = pt.get("dsmc") or {}
        fmt = lambda x, k=5: "–" if x is None else f"{x:.{k}f}"
        dsmc_d = "not run" if d.get("not_run") else "–" if d.get("d0_star") is None else \
            f"{d['d0_star']:.5f} ± {d['d0_star_std_error']:.5f} ({d.get('status')})"
        dev = "–" if d.get("deviation_std_errors") is None else f"{d['deviation_std_errors']:+.1f}"
        print(f"| {pt['mass_ratio']:g} | {pt['size_ratio']:g} | {pt['alpha']:g} | "
              f"{pt['heavy_intruder_beta']:.3f} | {fmt(t['first_temperature_ratio'])} | "
              f"{fmt(t['converged_temperature_ratio'])} | {fmt(d.get('temperature_ratio'))} | "
              f"{fmt(t['first_d0_star'])} | {fmt(t['converged_d0_star'])} | {dsmc_d} | {dev} |")


if __name__ == "__main__":
    main()
