#!/usr/bin/env python3
"""The README's table of a sweep: D* and D*/D*(alpha) per point and alpha, from the JSON of
`haff-analyze SWEEP_DIR --format json` (schema "haff-analyze-sweep/1").

One line per (d, N, packing fraction); per alpha the measured D* = D/D0_E (E 46) with its
standard error and the ratio to the dilute first-Sonine D*(alpha) (E 31) of Brey et al.,
Phys. Fluids 12, 876 (2000). A point the analysis flags (clustering, vortices, a departure from
Haff's law: not homogeneous) or measures on a window cut to its homogeneous part is marked,
one that could not be measured says so: never a number that looks like a result.

Usage: python3 scripts/sweep_table.py SWEEP.json [--relative-errors]
"""
import argparse
import json
import math
import sys


def fail(message):
    print(f"sweep_table.py: {message}", file=sys.stderr)
    sys.exit(1)


def cell(row):
    if row is None:
        return "–"
    if row.get("status") != "measured" or row.get("d_star") is None:
        return "not measured"
    d, e = row["d_star"], row.get("d_star_std_error")
    ratio, re = row.get("ratio"), row.get("ratio_std_error")
    if e is None or not math.isfinite(e):
        text = f"{d:.3f}"
    else:
        text = f"{d:.3f} ± {e:.3f}"
    if ratio is not None and re is not None:
        text += f" ({ratio:.3f})"
    marks = ""
    if row.get("homogeneous") is False:
        marks += "†"
    if row.get("cut_to_homogeneous"):
        marks += "‡"
    if not row.get("plateau_found", True):
        marks += "*"
    return text + marks


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("json")
    parser.add_argument("--relative-errors", action="store_true",
                        help="also print the largest relative error per point (a check of the 0.5 % target)")
    args = parser.parse_args()
    with open(args.json) as f:
        report = json.load(f)
    if report.get("schema") != "haff-analyze-sweep/1":
        fail(f"{args.json}: schema {report.get('schema')!r}; allowed: 'haff-analyze-sweep/1'")
    rows = report.get("rows", [])
    if not rows:
        fail(f"{args.json}: no rows")
    alphas = sorted({r["alpha"] for r in rows if r.get("alpha") is not None})
    points = {}
    for r in rows:
        key = (r.get("dim"), r.get("n_particles"), r.get("packing_fraction"))
        points.setdefault(key, {})[r.get("alpha")] = r
    head = "| d | N | phi | trajectories | " + " | ".join(f"alpha = {a:g}" for a in alphas) + " |"
    print(head)
    print("|" + "---|" * (4 + len(alphas)))
    for (d, n, phi), by_alpha in sorted(points.items(), key=lambda kv: (kv[0][0] or 0, kv[0][1] or 0, kv[0][2] or 0)):
        traj = sorted({r.get("trajectories") for r in by_alpha.values() if r.get("trajectories")})
        line = f"| {d} | {n} | {phi:g} | {', '.join(str(t) for t in traj)} | "
        line += " | ".join(cell(by_alpha.get(a)) for a in alphas) + " |"
        if args.relative_errors:
            rel = [r.get("relative_std_error") for r in by_alpha.values() if r.get("relative_std_error")]
            line += f" max rel. error {100 * max(rel):.2f} %" if rel else ""
        print(line)
    failed = [r for r in rows if r.get("status") == "failed"]
    print()
    print("D* = D/D0_E (E 46) ± standard error between trajectories; in brackets D*/D*(alpha), "
          "D*(alpha) the dilute first-Sonine value (E 31): 1 where the Enskog picture holds. "
          "† not homogeneous (clustering, vortices or a departure from Haff's law flagged); "
          "‡ plateau window cut to the homogeneous part of the run; * no plateau found.")
    if failed:
        print(f"{len(failed)} point(s) failed: " + ", ".join(f"{r['point']}: {r.get('notes')}" for r in failed))


if __name__ == "__main__":
    main()
