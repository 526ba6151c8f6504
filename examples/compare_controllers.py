"""Every registered controller on Test 1 (or Test 2): Table 1 and the figures, in one call.

Run: python examples/compare_controllers.py [--scenario test2] [--out runs/compare]
(the same as `puma-ftc compare test1 --out runs/compare`).
"""

import argparse

from puma_ftc.compare import CONTROLLERS, compare, markdown, table, write_report
from puma_ftc.scenarios import get_scenario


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
    try:  # as `puma-ftc compare`: clear errors before anything runs
        # the scenario sized to the run (its payload ramp spans it), as the CLI does
        scenario = get_scenario(args.scenario,
                                **({} if args.duration is None else {"duration": args.duration}))
        scenario.validate()  # a fault after the end of a short run
    except ValueError as exc:
        ap.error(f"{exc} (for a short run take a -nofault scenario, e.g. test1-nofault)"
                 if "outside the run" in str(exc) else str(exc))
    traces, failures = compare(scenario, names)
    print(markdown(table(traces), failures))
    for path in write_report(args.out, args.scenario, traces, failures):
        print("wrote", path)
    return traces


if __name__ == "__main__":
    main()
