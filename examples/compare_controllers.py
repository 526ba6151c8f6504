"""Every registered controller on Test 1 (or Test 2): Table 1 and the figures, in one call.

Run: python examples/compare_controllers.py [--scenario test2] [--out runs/compare]
(the same as `puma-ftc compare test1 --out runs/compare`).
"""

import argparse

from puma_ftc.compare import CONTROLLERS, compare, markdown, table, write_report
from puma_ftc.scenarios import checked_scenario


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="test1")
    ap.add_argument("--out", default="runs/compare")
    ap.add_argument("--controllers", default=None, help="comma-separated names (default: all)")
    ap.add_argument("--duration", type=float, default=None)
    args = ap.parse_args(argv)
    names = args.controllers.split(",") if args.controllers else None
    unknown = sorted(set(names or ()) - set(CONTROLLERS))
    if unknown:
        ap.error(f"unknown controller(s) {unknown}; known: {', '.join(CONTROLLERS)}")
    try:  # as `puma-ftc compare`: the scenario sized to the run (its payload ramp spans
        scenario = checked_scenario(args.scenario, args.duration)  # it), checked first
    except ValueError as exc:
        ap.error(str(exc))
    traces, failures = compare(scenario, names)
    print(markdown(table(traces), failures))
    for path in write_report(args.out, args.scenario, traces, failures):
        print("wrote", path)
    return traces


if __name__ == "__main__":
    main()
