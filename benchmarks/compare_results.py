"""Do two benchmark runs hold the same episodes with the same results (timing fields aside)?

    python benchmarks/compare_results.py BEFORE/results.jsonl AFTER/results.jsonl [--new-fields]

Prints how many episodes each file holds and lists every episode whose record differs
in anything but the timing fields (``report.TIMING_FIELDS``); exit status 1 if any
differs or an episode is in one file only. Used to check that a speed-up changed no
result: run ``bamax benchmark ... --out before/`` on the old code, the same command
with ``--out after/`` on the new, and compare.

``--new-fields``: AFTER's records may hold fields BEFORE's lack (a release that records
more, such as SPEC section 10's ``comm_range``, ``stall`` and ``stalls``); each such field
is listed with the values it takes, and every field BEFORE has must still be equal. Episodes
are then matched on BEFORE's key fields, the new ones at their defaults.
"""

from __future__ import annotations

import argparse
import json
import sys

from bamax.experiments import report


def load(path: str) -> dict:
    with open(path) as file:
        return {report.episode_key(r): report.without_timing(r) for r in map(json.loads, file)}


def drop_new_fields(before: dict, after: dict) -> dict:
    """AFTER's records cut to the fields BEFORE's records have; prints what was cut."""
    known = {name for record in before.values() for name in record}
    new: dict[str, set] = {}
    for record in after.values():
        for name in set(record) - known:
            new.setdefault(name, set()).add(json.dumps(record[name]))
    for name, values in sorted(new.items()):
        shown = sorted(values)[:5]
        print(f"new field {name!r} in AFTER, values: {', '.join(shown)}{' ...' if len(values) > 5 else ''}")
    return {key: {k: v for k, v in record.items() if k in known} for key, record in after.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--new-fields", action="store_true", help="allow fields only AFTER's records have")
    args = parser.parse_args()
    before, after = load(args.before), load(args.after)
    if args.new_fields:
        after = drop_new_fields(before, after)
    only = sorted(set(before) ^ set(after))
    differ = sorted(k for k in set(before) & set(after) if before[k] != after[k])
    print(f"{len(before)} episodes before, {len(after)} after; {len(only)} in one file only, {len(differ)} differ")
    for key in (only + differ)[:20]:
        print("  ", dict(zip(report.KEY_FIELDS, key)))
    return 1 if only or differ else 0


if __name__ == "__main__":
    sys.exit(main())
