#!/usr/bin/env python3
"""Markdown table of a `haff stress --json FILE` report (the README's "Stability" table).

Usage: python3 scripts/stress_table.py REPORT.json > table.md
"""

import json
import sys


def num(x, fmt):
    return "–" if x is None else format(x, fmt)


def main(path):
    with open(path) as f:
        report = json.load(f)
    if report.get("schema") != "haff-stress-1":
        sys.exit(f"{path}: not a haff stress report (schema {report.get('schema')!r})")
    print(
        "| engine | case | outcome | collisions | coll./particle | ln T at end | wall s "
        "| worst overlap (sigma) | worst \\|P\\|/Σ\\|v\\| | worst E rise / drift | worst E book "
        "| worst \\|T/T_b − 1\\| | worst \\|n/(2τR) − 1\\| | D* dev (s.e.) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for c in report["cases"]:
        w = c["worst"]
        energy = w["energy_drift"] if w["energy_drift"] is not None else w["energy_increase"]
        if c["failures"]:
            outcome = c["outcome"] + " **FAILED: " + "; ".join(c["failures"]) + "**"
        else:
            outcome = c["outcome"]
        print(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |".format(
                c["engine"],
                c["case"],
                outcome,
                c["collisions"],
                num(c["collisions_per_particle"], ".2f"),
                num(c["ln_temperature"], ".1f"),
                num(c["wall_seconds"], ".2f"),
                num(w["overlap"], ".1e"),
                num(w["momentum"], ".1e"),
                num(energy, ".1e"),
                num(w["energy_bookkeeping"], ".1e"),
                num(w["temperature_ratio"], ".4f"),
                num(w["collision_rate"], ".4f"),
                num(w["d_star_deviation"], ".1f"),
            )
        )


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
