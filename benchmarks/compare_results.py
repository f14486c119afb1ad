"""Do two benchmark runs hold the same episodes with the same results (timing fields aside)?

    python benchmarks/compare_results.py BEFORE/results.jsonl AFTER/results.jsonl

Prints how many episodes each file holds and lists every episode whose record differs
in anything but the timing fields (``report.TIMING_FIELDS``); exit status 1 if any
differs or an episode is in one file only. Used to check that a speed-up changed no
result: run ``bamax benchmark ... --out before/`` on the old code, the same command
with ``--out after/`` on the new, and compare.
"""

from __future__ import annotations

import argparse
import json
import sys

from bamax.experiments import report


def load(path: str) -> dict:
    with open(path) as file:
        return {report.episode_key(r): report.without_timing(r) for r in map(json.loads, file)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    args = parser.parse_args()
    before, after = load(args.before), load(args.after)
    only = sorted(set(before) ^ set(after))
    differ = sorted(k for k in set(before) & set(after) if before[k] != after[k])
    print(f"{len(before)} episodes before, {len(after)} after; {len(only)} in one file only, {len(differ)} differ")
    for key in (only + differ)[:20]:
        print("  ", dict(zip(report.KEY_FIELDS, key)))
    return 1 if only or differ else 0


if __name__ == "__main__":
    sys.exit(main())
