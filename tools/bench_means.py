#!/usr/bin/env python3
"""The benchmark's means over several `atu bench tracking --json` files.

    python3 tools/bench_means.py FILE.json [FILE.json ...] [--methods atu per_frame_smoothed ...]
                                 [--against atu]

The README's six-sequence means come from runs that split the sequences over several processes
(one `--sequences` file each, one thread each), so each JSON holds a few of the six. This script
gathers every file's per-sequence entries and prints, for each method:
  - one row per sequence: MPJPE, PA-MPJPE, PVE (m), acceleration error (m/s^2), the depth and
    image-plane parts of the joint error (m), the tracking seconds, the iterations run (the
    per-frame refinement's in brackets) and whether the fit stopped as converged;
  - the mean over the sequences that method has, weighted equally per sequence as
    `atu bench tracking` weights them.
With --against M, each other method's margin under M (the other's mean less M's, mm and m/s^2:
positive where M is better), over the sequences both have.
A sequence that two files hold for the same method is refused (which run is meant?), as is a
file that is not the benchmark's JSON. Only the standard library is needed.
"""
import argparse
import json
import sys

# (JSON key, column width, decimals) of the printed metrics, in column order.
COLUMNS = [("mpjpe", 8, 4), ("pa_mpjpe", 10, 4), ("pve", 8, 4), ("accel", 8, 2), ("depth_error", 8, 4),
           ("image_plane_error", 8, 4)]
METRICS = [k for k, _, _ in COLUMNS]


def fail(message):
    sys.exit(f"bench_means: {message}")


def load(paths):
    """{method: {sequence: (entry, path)}} from every file, in the order given."""
    table = {}
    for path in paths:
        try:
            with open(path, encoding="utf-8") as f:
                data = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            fail(f"{path}: cannot read it as JSON ({e})")
        methods = data.get("methods") if isinstance(data, dict) else None
        if not isinstance(methods, dict) or not methods:
            fail(f"{path}: expected the JSON of `atu bench tracking --json` (a non-empty \"methods\" object)")
        for method, block in methods.items():
            per = block.get("per_sequence") if isinstance(block, dict) else None
            if not isinstance(per, list):
                fail(f"{path}: method {method} has no \"per_sequence\" list")
            for entry in per:
                missing = [k for k in ["sequence"] + METRICS if k not in entry]
                if missing:
                    fail(f"{path}: a {method} entry lacks {', '.join(missing)}")
                name = entry["sequence"]
                seen = table.setdefault(method, {})
                if name in seen:
                    fail(f"{path}: {method} / {name} is also in {seen[name][1]}; give each sequence once")
                seen[name] = (entry, path)
    return table


def mean_of(rows, key):
    return sum(r[key] for r in rows) / len(rows)


def metric_cells(value_of):
    return "".join(f"{value_of(k):{w}.{p}f}" for k, w, p in COLUMNS)


def print_method(method, sequences):
    print(f"{method}:")
    print(f"  {'sequence':<18}{'MPJPE':>8}{'PA-MPJPE':>10}{'PVE':>8}{'accel':>8}{'depth':>8}{'image':>8}"
          f"{'seconds':>9}  iterations")
    for name, (e, _) in sequences.items():
        refine = e.get("refine_iterations", 0)
        iters = f"{e.get('iterations', 0)}" + (f" ({refine} refining)" if refine else "")
        if e.get("converged"):
            iters += ", converged"
        print(f"  {name:<18}{metric_cells(lambda k: e[k])}{e.get('seconds', 0):9.0f}  {iters}")
    rows = [e for e, _ in sequences.values()]
    print(f"  {'mean of ' + str(len(rows)):<18}{metric_cells(lambda k: mean_of(rows, k))}")


def print_margins(table, against, methods):
    base = table[against]
    for method in methods:
        if method == against:
            continue
        common = [s for s in table[method] if s in base]
        if not common:
            print(f"margin of {against} over {method}: no sequence in common")
            continue
        mine = [base[s][0] for s in common]
        theirs = [table[method][s][0] for s in common]
        d = {k: mean_of(theirs, k) - mean_of(mine, k) for k in METRICS}
        print(f"margin of {against} over {method} ({len(common)} sequences): MPJPE {d['mpjpe'] * 1000:.1f} mm, "
              f"PA-MPJPE {d['pa_mpjpe'] * 1000:.1f} mm, PVE {d['pve'] * 1000:.1f} mm, accel {d['accel']:.2f} m/s^2")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("files", nargs="+", help="`atu bench tracking --json` outputs")
    parser.add_argument("--methods", nargs="+", help="methods to print (default: every one found)")
    parser.add_argument("--against", help="print the other methods' margins under this one")
    args = parser.parse_args()
    table = load(args.files)
    methods = args.methods or list(table)
    for m in methods + ([args.against] if args.against else []):
        if m not in table:
            fail(f"no file holds method {m} (found: {', '.join(table)})")
    for m in methods:
        print_method(m, table[m])
    if args.against:
        print_margins(table, args.against, methods)


if __name__ == "__main__":
    main()
