#!/usr/bin/env python3
"""Compares two output trees of stablegrasp (run, localize, segment, generate) file by file,
timings aside: JSON files with keys that hold times (*_ms*, seconds, latency*) and the version in
the fingerprint removed, the BOP19 CSV without its time column, every other file byte for byte.
Usage: compare_outputs.py OLD_DIR NEW_DIR. Prints each difference; exit 1 if there is one."""
import json
import os
import re
import sys

TIMING = re.compile(r"(_ms|^ms_|^seconds$|^latency|_seconds$|per_s$)")


def strip(value):
    if isinstance(value, dict):
        return {k: (re.sub(r"^stablegrasp \S+", "stablegrasp", v) if k == "fingerprint" else strip(v))
                for k, v in value.items() if not TIMING.search(k)}
    if isinstance(value, list):
        return [strip(v) for v in value]
    return value


def canonical(path):
    if path.endswith(".json"):
        with open(path) as f:
            return json.dumps(strip(json.load(f)), sort_keys=True)
    if path.endswith("_bop19.csv"):
        with open(path) as f:
            return "\n".join(",".join(line.rstrip("\n").split(",")[:-1]) for line in f)
    with open(path, "rb") as f:
        return f.read()


def files(root):
    out = set()
    for d, _, names in os.walk(root):
        for n in names:
            out.add(os.path.relpath(os.path.join(d, n), root))
    return out


def main():
    old, new = sys.argv[1], sys.argv[2]
    a, b = files(old), files(new)
    diffs = [f"only in {old}: {f}" for f in sorted(a - b)] + [f"only in {new}: {f}" for f in sorted(b - a)]
    for f in sorted(a & b):
        if canonical(os.path.join(old, f)) != canonical(os.path.join(new, f)):
            diffs.append(f"differs: {f}")
    for d in diffs:
        print(d)
    print(f"{len(a & b)} files compared, {len(diffs)} differences")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
