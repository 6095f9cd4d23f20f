#!/usr/bin/env python3
"""The intruder figures with every engine on them: T0/T and D0* = D0/D0_ref against the mass
ratio, from the study JSONs of scripts/intruder_study.py (the prescribed Maxwellian bath and the
DSMC gas engine, bath = "hcs"), the theory (converged with the gas's Sonine HCS and with the
Maxwellian bath, haff's second Sonine approximation of docs/kinetic_theory.md §8.11 from
`haff theory --intruder ... --converged`, first Sonine), and MD runs of intruders
(`[[md.species]]`, read from their summary.json and `haff-analyze --species NAME`).

Usage: python3 scripts/intruder_figures.py --prescribed FILE.json --hcs FILE.json --out DIR
           [--md RUN_DIR ...] [--species intruder] [--alpha 0.9]
           [--haff target/release/haff] [--analyze target/release/haff-analyze]
Both study files must be of one dimension and grid. MD points are drawn where an MD run's
intruder (mass ratio, size ratio, alpha) is on the grid. Writes DIR/intruders_all_temperature_ratio.png,
DIR/intruders_all_d0_star.png and DIR/intruders_all.json (every number drawn, with the commands).
"""

import argparse
import json
import math
import os
import subprocess
import sys


def fail(message):
    print(f"intruder_figures.py: error: {message}", file=sys.stderr)
    sys.exit(1)


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"{' '.join(cmd)} failed: {r.stderr[-2000:]}")
    return r.stdout


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        fail(f"{path}: {e}")


def key(p):
    return (p["mass_ratio"], p["size_ratio"], p["alpha"], p["alpha0"])


def second_sonine(args, dim, m, w, alpha, alpha0, commands):
    spec = f"mass_ratio={m!r},size_ratio={w!r},alpha0={alpha0!r}"
    cmd = [args.haff, "theory", "--dim", str(dim), "--alpha", repr(alpha), "--intruder", spec,
           "--converged", "--terms", "2", "--format", "json"]
    commands.append(" ".join(cmd))
    row = json.loads(run(cmd))["rows"][0]
    return row["second_sonine"]


def md_points(args, commands):
    """(mass ratio, size ratio, alpha, alpha0) -> T0/T_gas and D0* with errors, per MD run."""
    out = {}
    for d in args.md:
        summary = load(os.path.join(d, "summary.json"))
        cmd = [args.analyze, d, "--species", args.species, "--format", "json"]
        commands.append(" ".join(cmd))
        report = json.loads(run(cmd))
        for a in summary.get("alphas", []):
            species = {s["name"]: s for s in a.get("species") or []}
            if args.species not in species:
                fail(f"{d}: no species {args.species!r} in summary.json")
            s, gas = species[args.species], (a.get("species") or [{}])[0]
            group = next((g for g in report["groups"] if abs(g["alpha"] - a["alpha"]) < 1e-12), None)
            i = (group or {}).get("intruder") or {}
            k = (s["mass"] / gas["mass"], s["diameter"] / gas["diameter"], a["alpha"],
                 i.get("alpha0", a["alpha"]))
            dd = i.get("d0_star") or {}
            out[k] = {
                "run": d,
                "temperature_ratio": s.get("temperature_ratio_to_gas"),
                "temperature_ratio_std_error": s.get("stderr_temperature_ratio_to_gas"),
                "d0_star": dd.get("value"),
                "d0_star_std_error": dd.get("std_error"),
                "status": ((group or {}).get("d_star") or {}).get("status"),
            }
    return out


def figure(points, quantity, ylabel, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.0, 5.0))
    series = {}
    for p in points:
        series.setdefault((p["size_ratio"], p["alpha"]), []).append(p)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    # Log axes: a non-positive value (a Sonine approximation past its validity) is not drawn;
    # it stays in the JSON.
    nan = lambda x: math.nan if x is None or x <= 0 else x
    for k, ((w, a), ps) in enumerate(sorted(series.items())):
        c = colours[k % len(colours)]
        ps.sort(key=lambda p: p["mass_ratio"])
        m = [p["mass_ratio"] for p in ps]
        lab = f"omega = {w:g}, alpha = {a:g}"
        ax.plot(m, [nan(p["theory"]["converged_hcs"][quantity]) for p in ps], "-", color=c,
                label=f"{lab}: converged, gas HCS")
        ax.plot(m, [nan(p["theory"]["converged_maxwellian_bath"][quantity]) for p in ps], "-",
                color=c, lw=0.6, alpha=0.6, label="  converged, Maxwellian bath")
        ax.plot(m, [nan(p["theory"]["second_sonine"][quantity]) for p in ps], "--", color=c,
                lw=0.8, label="  second Sonine (§8.11)")
        ax.plot(m, [nan(p["theory"]["first"][quantity]) for p in ps], ":", color=c,
                label="  Maxwellian / first Sonine")
        for engine, marker, face, name in [("dsmc_bath", "o", "none", "DSMC, Maxwellian bath"),
                                           ("dsmc_gas", "s", c, "DSMC, gas engine"),
                                           ("md", "*", c, "MD")]:
            dm = [p for p in ps if (p.get(engine) or {}).get(quantity) is not None]
            if dm:
                ax.errorbar([p["mass_ratio"] * (1.06 if engine == "dsmc_gas" else 1.0) for p in dm],
                            [p[engine][quantity] for p in dm],
                            yerr=[p[engine].get(quantity + "_std_error") or 0.0 for p in dm],
                            fmt=marker, color=c, mfc=face, ms=7 if engine == "md" else 4,
                            label=f"  {name}")
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("mass ratio m0/m")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=5.5, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--prescribed", required=True)
    p.add_argument("--hcs", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--md", action="append", default=[])
    p.add_argument("--species", default="intruder")
    p.add_argument("--haff", default="target/release/haff")
    p.add_argument("--analyze", default="target/release/haff-analyze")
    args = p.parse_args()
    for b in (args.haff, args.analyze):
        if not os.path.isfile(b):
            fail(f"{b}: not found (cargo build --release)")
    bath, gas = load(args.prescribed), load(args.hcs)
    if bath.get("dim") != gas.get("dim"):
        fail(f"dimensions differ: {bath.get('dim')} and {gas.get('dim')}")
    if gas.get("bath") != "hcs":
        fail(f"{args.hcs}: not a gas-engine study (bath = {gas.get('bath')!r})")
    dim = gas["dim"]
    by_key = {key(q): q for q in bath["points"]}
    commands = []
    md = md_points(args, commands)
    points = []
    for q in gas["points"]:
        k = key(q)
        if k not in by_key:
            fail(f"{args.prescribed}: no point {k} of {args.hcs}")
        b = by_key[k]
        pick = lambda d, t, x: None if not d or d.get(x) is None else d.get(x)
        entry = {
            "mass_ratio": k[0], "size_ratio": k[1], "alpha": k[2], "alpha0": k[3],
            "theory": {
                "converged_hcs": {"temperature_ratio": q["theory"]["converged_temperature_ratio"],
                                  "d0_star": q["theory"]["converged_d0_star"]},
                "converged_maxwellian_bath": {
                    "temperature_ratio": b["theory"]["converged_temperature_ratio"],
                    "d0_star": b["theory"]["converged_d0_star"]},
                "second_sonine": second_sonine(args, dim, *k, commands),
                "first": {"temperature_ratio": q["theory"]["first_temperature_ratio"],
                          "d0_star": q["theory"]["first_d0_star"]},
            },
        }
        for name, src in (("dsmc_bath", b), ("dsmc_gas", q)):
            d = src.get("dsmc") or {}
            if d.get("d0_star") is not None:
                entry[name] = {"temperature_ratio": d.get("temperature_ratio"),
                               "d0_star": d["d0_star"], "d0_star_std_error": d.get("d0_star_std_error"),
                               "status": d.get("status"), "config": d.get("config")}
        near = [v for mk, v in md.items()
                if all(abs(a - c) < 1e-9 * max(1.0, abs(c)) for a, c in zip(mk, k))]
        if near:
            entry["md"] = near[0]
        points.append(entry)
    os.makedirs(args.out, exist_ok=True)
    figure(points, "temperature_ratio", "T0/T", os.path.join(args.out, "intruders_all_temperature_ratio.png"))
    figure(points, "d0_star", "D0* = D0/D0_ref", os.path.join(args.out, "intruders_all_d0_star.png"))
    with open(os.path.join(args.out, "intruders_all.json"), "w") as f:
        json.dump({"dim": dim, "prescribed": args.prescribed, "hcs": args.hcs, "md": args.md,
                   "commands": commands, "points": points}, f, indent=1)
    drawn = sum(1 for x in points if "md" in x)
    print(f"intruder_figures.py: {len(points)} points, {drawn} with MD -> {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
