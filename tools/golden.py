"""Run the golden runs (tests/golden/runs.py) and compare them with, or record them in,
tests/golden/golden.json.

    python tools/golden.py                     # compare every fast run, print what differs
    python tools/golden.py --slow              # the full default run too (a minute or more)
    python tools/golden.py --why "the reason"  # record what differs, keeping the old values

A refactoring must change no fingerprint. A deliberate change of the learning rules changes
some: record them with the reason, which the file keeps beside the old values.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from golden.runs import GOLDEN, RUNS  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--slow", action="store_true", help="also the slow runs")
    parser.add_argument("--why", default=None, help="record what differs, for this reason")
    args = parser.parse_args()
    data = json.loads(GOLDEN.read_text())
    changed = 0
    for name, (run, slow) in RUNS.items():
        if slow and not args.slow:
            continue
        now = run()
        entry = data["runs"].setdefault(name, {"now": None, "before": []})
        if entry["now"] == now:
            print(f"same     {name}")
            continue
        changed += 1
        print(f"CHANGED  {name}: {entry['now']} -> {now}")
        if args.why:
            if entry["now"] is not None:
                entry["before"].insert(0, {"values": entry["now"], "changed_by": args.why})
            entry["now"] = now
    if changed and args.why:
        GOLDEN.write_text(json.dumps(data, indent=2) + "\n")
        print(f"recorded {changed} changed run(s) in {GOLDEN}")
    elif changed:
        print(f"{changed} run(s) differ; give --why to record them")
    return 1 if changed and not args.why else 0


if __name__ == "__main__":
    sys.exit(main())
