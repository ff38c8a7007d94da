#!/usr/bin/env python3
"""How long the two rayon workers sit idle, from `perf record -e cpu-clock`
samples: a worker that is running gets a sample every 1/F s, so a longer
gap between two of its samples is time it was not running (waiting at the
end of a parallel region, or asleep while the main thread runs alone).

    SVRF_THREADS=2 taskset -c 0,1 perf record -e cpu-clock -F 999 -o perf.data \\
        target/release/examples/kernel_step_ab heads fit-paper 4
    perf script -i perf.data -F tid,time,ip,sym > samples.txt
    scripts/perf-idle.py samples.txt 999 SKIP_SECONDS > idle.json

SKIP_SECONDS leaves out the run's start (setup, the first steps). Prints
one JSON object: each worker's share of the time it was running, the idle
thread-seconds, the gaps by length, and what the other worker ran while
one waited (by symbol, the sample's own frame).
"""
import bisect
import collections
import json
import re
import sys


def samples(path):
    """(time, tid, symbol) of every sample, in time order."""
    out = []
    for line in open(path):
        parts = line.split(None, 3)
        if len(parts) < 3:
            continue
        sym = parts[3].strip() if len(parts) > 3 else "?"
        out.append((float(parts[1].rstrip(":")), int(parts[0]), re.sub(r"::h[0-9a-f]{16}$", "", sym)))
    out.sort()
    return out


def main():
    if len(sys.argv) != 4:
        sys.exit("usage: perf-idle.py SAMPLES.txt SAMPLING_HZ SKIP_SECONDS")
    path, freq, skip = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    period = 1.0 / freq
    rows = samples(path)
    if not rows:
        sys.exit(f"perf-idle.py: {path} holds no samples (expected `perf script -F tid,time,ip,sym` output)")
    start = rows[0][0] + skip
    rows = [r for r in rows if r[0] >= start]
    counts = collections.Counter(tid for _, tid, _ in rows)
    workers = [tid for tid, _ in counts.most_common(2)]
    if len(workers) < 2:
        sys.exit(f"perf-idle.py: {path} has samples from fewer than two threads after {skip} s (run with SVRF_THREADS=2)")
    end = rows[-1][0]
    by = {w: [(t, s) for t, tid, s in rows if tid == w] for w in workers}
    span = end - start
    # A gap is idle when it is longer than 2.5 sampling periods.
    idle, lengths, meanwhile = 0.0, collections.Counter(), collections.Counter()
    bins = [0.001, 0.003, 0.01, 0.03, 0.1, float("inf")]
    for w in workers:
        other = by[[x for x in workers if x != w][0]]
        other_times = [t for t, _ in other]
        for (ta, _), (tb, _) in zip(by[w], by[w][1:]):
            gap = tb - ta
            if gap <= 2.5 * period:
                continue
            idle += gap - period
            lengths[next(b for b in bins if gap < b)] += gap - period
            for k in range(bisect.bisect_left(other_times, ta), bisect.bisect_left(other_times, tb)):
                meanwhile[other[k][1]] += period
    meanwhile_total = sum(meanwhile.values())
    print(json.dumps({
        "seconds_analysed": round(span, 3),
        "sampling_hz": freq,
        "workers_running_share": [round(len(by[w]) * period / span, 4) for w in workers],
        "other_threads_sample_share": round(1 - sum(counts[w] for w in workers) / len(rows), 4),
        "idle_thread_seconds": round(idle, 3),
        "idle_share_of_both_workers": round(idle / (2 * span), 4),
        "idle_seconds_by_gap_length": {("< %g ms" % (b * 1e3) if b != float("inf") else ">= 100 ms"): round(lengths[b], 3) for b in bins},
        "other_worker_ran_meanwhile_share": {s: round(c / meanwhile_total, 4) for s, c in meanwhile.most_common(8)},
    }, indent=1))


if __name__ == "__main__":
    main()
