#!/usr/bin/env python3
"""Before → after on the peers' workloads (W1–W3): runs the `workload`
example of two builds interleaved, round by round, 2 threads each
(SVRF_THREADS=2 taskset -c 0,1), and writes each round's median step time,
the median over rounds, and the first three losses (equal losses: the same
arithmetic) to a JSON file.

    scripts/workload-before-after.py BEFORE_EXAMPLE AFTER_EXAMPLE ROUNDS OUT.json

Each *_EXAMPLE is a built `target/release/examples/workload`.
"""
import json
import os
import statistics
import subprocess
import sys
import time

WORKLOADS = [("W1 nerf-coarse", "nerf-coarse", 5), ("W2 nerf-tiny", "nerf-tiny", 20), ("W3 disc", "disc", 20)]


def run(binary, name, steps):
    env = dict(os.environ, SVRF_THREADS="2")
    out = subprocess.run(["taskset", "-c", "0,1", binary, name, str(steps)], env=env, capture_output=True, text=True,
                         check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    before, after, rounds, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    runs = []
    for r in range(1, rounds + 1):
        order = [("before", before), ("after", after)] if r % 2 else [("after", after), ("before", before)]
        for label, binary in order:
            for title, name, steps in WORKLOADS:
                d = run(binary, name, steps)
                runs.append({"round": r, "build": label, "workload": title, "median_ms": d["median_ms"],
                             "first3_losses": d["first3_losses"]})
                print(f"round {r} {label:6} {title}: {d['median_ms']:.1f} ms", file=sys.stderr)
    table = {}
    for title, _, _ in WORKLOADS:
        row = {}
        for label in ("before", "after"):
            ms = [x["median_ms"] for x in runs if x["workload"] == title and x["build"] == label]
            row[label] = statistics.median(ms)
        row["after_over_before"] = row["after"] / row["before"]
        losses = {label: [x["first3_losses"] for x in runs if x["workload"] == title and x["build"] == label][0]
                  for label in ("before", "after")}
        row["same_losses"] = losses["before"] == losses["after"]
        table[title] = row
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    doc = {
        "what": "median step time (ms) of the workload example of two builds, interleaved round by round "
        "(the order alternates), 2 threads; median over rounds; same_losses: the first three losses are equal",
        "command": f"scripts/workload-before-after.py {before} {after} {rounds} {out}",
        "commit": commit,
        "date": time.strftime("%Y-%m-%d"),
        "seed": "the workloads' own (from_seed(0))",
        "median_of_rounds": table,
        "runs": runs,
    }
    with open(out + ".tmp", "w") as f:
        json.dump(doc, f, indent=2)
    os.replace(out + ".tmp", out)


if __name__ == "__main__":
    main()
