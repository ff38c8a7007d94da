#!/usr/bin/env python3
"""Before → after: runs two builds of the same criterion
benches (`fit_step` and `workloads`) interleaved, pass by pass, and writes
every criterion median plus the median over passes to a JSON file.

    scripts/bench-before-after.py BEFORE_TARGET AFTER_TARGET PASSES OUT.json

Each *_TARGET is a cargo target directory holding `release/deps/fit_step-*`
and `release/deps/workloads-*` (built with `cargo bench --no-run`). Runs on
2 threads (`SVRF_THREADS=2 taskset -c 0,1`). `BENCHES='{"workloads": ["W1
nerf-coarse"], "adv_step": ["fast"]}'` picks other benches and filters.
"""
import glob
import json
import os
import re
import statistics
import subprocess
import sys
import time

BENCHES = json.loads(os.environ.get("BENCHES", "null")) or {
    "fit_step": ["fast", "5 views"],
    "workloads": ["W2 nerf-tiny", "W3 disc"],
}
LINE = re.compile(r"^(\S.*?)\s*\n?\s+time:\s+\[\S+ \S+ (\S+) (\S+) \S+ \S+\]", re.M)
UNIT = {"ns": 1e-6, "µs": 1e-3, "us": 1e-3, "ms": 1.0, "s": 1e3}


def binary(target, name):
    paths = [p for p in glob.glob(f"{target}/release/deps/{name}-*") if not p.endswith(".d")]
    if not paths:
        sys.exit(f"no {name} bench binary under {target}/release/deps (cargo bench --no-run)")
    return max(paths, key=os.path.getmtime)


def run(path, filt):
    env = dict(os.environ, SVRF_THREADS="2")
    out = subprocess.run(
        ["taskset", "-c", "0,1", path, "--bench", filt], env=env, capture_output=True, text=True, check=True
    ).stdout
    return {name.strip(): float(v) * UNIT[u] for name, v, u in LINE.findall(out)}


def main():
    before, after, passes, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    runs = []
    for p in range(1, passes + 1):
        for label, target in (("before", before), ("after", after)):
            for bench, filters in BENCHES.items():
                path = binary(target, bench)
                for f in filters:
                    for name, ms in run(path, f).items():
                        runs.append({"pass": p, "build": label, "bench": name, "median_ms": ms})
                        print(f"pass {p} {label:6} {name}: {ms:.2f} ms", file=sys.stderr)
    summary = {}
    for r in runs:
        summary.setdefault(r["bench"], {}).setdefault(r["build"], []).append(r["median_ms"])
    table = {
        b: {k: statistics.median(v) for k, v in d.items()} | {"passes": len(d.get("after", []))}
        for b, d in summary.items()
    }
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    doc = {
        "what": "criterion medians (ms) of the same benches built before and after, interleaved pass by pass, "
        "2 threads (SVRF_THREADS=2 taskset -c 0,1); 'median_of_passes' is the median over passes of each "
        "pass's criterion median",
        "command": f"scripts/bench-before-after.py {before} {after} {passes} {out}",
        "commit": commit,
        "date": time.strftime("%Y-%m-%d"),
        "seed": "the benches' own (procedural car 0; workloads from_seed(0))",
        "median_of_passes": table,
        "runs": runs,
    }
    with open(out + ".tmp", "w") as f:
        json.dump(doc, f, indent=2)
    os.replace(out + ".tmp", out)


if __name__ == "__main__":
    main()
