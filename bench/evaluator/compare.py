#!/usr/bin/env python3
"""Two bench_evaluator builds side by side, in one run.

    bench/evaluator/compare.py BASELINE NEW [--rounds 3] [--modes compute,latency]
                               [--iterations 1000]

Runs the two executables in alternation (baseline, new, baseline, new, ...) so that both see
the same machine load, then prints, for every output line the two have in common, the median
over the rounds of its p50 and p99 and the ratio baseline / new. A baseline is any earlier
commit's build, e.g.
    git worktree add /tmp/base <commit> && cmake -S /tmp/base -B /tmp/base/build \\
        -G Ninja -DCMAKE_BUILD_TYPE=Release && cmake --build /tmp/base/build --target bench_evaluator
"""
import argparse
import re
import statistics
import subprocess
import sys

LINE = re.compile(r"^(compute|latency)\s+(.*?)\s+n=\d+")
COMPUTE = re.compile(r"thread CPU p50 ([\d.]+) us p99 ([\d.]+) us")
LATENCY = re.compile(r"p50 ([\d.]+) us\s+p99 ([\d.]+) us")


def run(binary, mode, iterations):
    out = subprocess.run([binary, mode, "--iterations", str(iterations)], capture_output=True,
                         text=True, check=True).stdout
    found = {}
    for line in out.splitlines():
        m = LINE.match(line)
        if not m:
            continue
        numbers = (COMPUTE if m.group(1) == "compute" else LATENCY).search(line)
        if numbers:
            found[f"{m.group(1)} {m.group(2)}"] = (float(numbers.group(1)), float(numbers.group(2)))
    return found


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("baseline")
    p.add_argument("new")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--modes", default="compute,latency")
    p.add_argument("--iterations", type=int, default=1000)
    a = p.parse_args()
    samples = {"baseline": {}, "new": {}}
    for r in range(a.rounds):
        for mode in a.modes.split(","):
            for name, binary in (("baseline", a.baseline), ("new", a.new)):
                if sys.stderr.isatty():
                    print(f"\rround {r + 1}/{a.rounds}: {mode} {name}   ", end="", file=sys.stderr)
                for key, value in run(binary, mode, a.iterations).items():
                    samples[name].setdefault(key, []).append(value)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    print(f"{'line':<58} {'baseline p50':>12} {'new p50':>9} {'ratio':>6}"
          f" {'baseline p99':>12} {'new p99':>9} {'ratio':>6}   (µs; compute = thread CPU)")
    for key in samples["baseline"]:
        if key not in samples["new"]:
            continue
        b = [statistics.median(v[i] for v in samples["baseline"][key]) for i in (0, 1)]
        n = [statistics.median(v[i] for v in samples["new"][key]) for i in (0, 1)]
        print(f"{key:<58} {b[0]:>12.1f} {n[0]:>9.1f} {b[0] / n[0]:>5.1f}x"
              f" {b[1]:>12.1f} {n[1]:>9.1f} {b[1] / n[1]:>5.1f}x")


if __name__ == "__main__":
    main()
