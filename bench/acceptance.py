#!/usr/bin/env python3
"""Issue 11's speed acceptance figures, whole process, measured by this script
(wall clock and the child's own peak RSS from wait4), for one fleetpick binary
or for two side by side (before, after: best of N each, the two binaries and
the Python reference taking turns run by run).

Usage: bench/acceptance.py [--before OLD_BIN] [--repeat 3] NEW_BIN

Figures (docs/benchmarks.md, "Speed acceptance"):
  default   `fleetpick simulate`, the embedded default scenario     < 0.15 s
  site      the default scenario on a 99 x 102 generated site:
            the CLI's site build time and the process's peak RSS  < 5 s, < 1 GB
  large     bench/scenarios/large.yaml: 1,000 robots, 300 pickers, 8 h
                                                                   < 2 s whole
  x3        the same with every demand and capacity x 3 (3,000 robots,
            900 pickers, 66,000 orders/h, 120 lanes at each station):
            exponent of sim time, log(t3000 / t1000) / log 3      <= 1.1
            (best of min(repeat, 2) runs; the others best of repeat)
  mmc       bench/scenarios/mmc.yaml against bench/mmc_heapq.py (same
            M/M/10, rho 0.9, 168 h): whole process per customer  >= 5x
"""
import argparse
import math
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
LARGE = os.path.join(HERE, "scenarios", "large.yaml")
MMC = os.path.join(HERE, "scenarios", "mmc.yaml")
X3 = ["--set", "robots.count=3000", "--set", "pickers.count=900",
      "--set", "orders.rate_per_hour=66000", "--set", "induction.lanes=120",
      "--set", "packing.lanes=120"]
SITE = ["--set", "layout.generate.aisles=99", "--set", "layout.generate.bays_per_side=102"]


def run(cmd):
    """(wall s, peak RSS MB, stdout+stderr) of one whole process."""
    start = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    out = p.stdout.read().decode()
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"failed ({status}): {' '.join(cmd)}\n{out}")
    return wall, usage.ru_maxrss / 1024.0, out


def seconds(text):
    """'1 215 ms' or '10.3 s' (the CLI's timing lines) in seconds."""
    text = text.replace("\u202f", "").replace(" ", "")
    return float(text[:-2]) / 1000 if text.endswith("ms") else float(text[:-1])


def cli_times(out):
    m = re.search(r"site built in ([\d .,]+ m?s), simulated ([\d ]+) events in ([\d .,]+ m?s)", out)
    if not m:
        sys.exit(f"no timing line in:\n{out}")
    return seconds(m.group(1)), int(m.group(2).replace(" ", "")), seconds(m.group(3))


def best_of(cmds, repeat):
    """Per command, the fastest of `repeat` runs: (wall, rss, site s, events,
    sim s, output). The commands take turns run by run, so a slow spell of a
    noisy machine falls on each of them alike."""
    runs = [[] for _ in cmds]
    for _ in range(repeat):
        for i, cmd in enumerate(cmds):
            wall, rss, out = run(cmd)
            site, events, sim = cli_times(out) if "site built" in out else (0, 0, 0)
            runs[i].append((wall, rss, site, events, sim, out))
    return [min(r, key=lambda x: x[0]) for r in runs]


def measure(binaries, repeat):
    """The figures of each binary, and Python's M/M/c run (wall, customers,
    in-loop s), every figure measured with the binaries interleaved."""
    figures = [{} for _ in binaries]

    def each(args, n, extra=()):
        return best_of([[b, "simulate"] + args for b in binaries] + list(extra), n)

    for f, r in zip(figures, each([], repeat)):
        f["default wall s"], f["default rss MB"] = r[0], r[1]
    for f, r in zip(figures, each(SITE + ["--set", "shift=1h"], 1)):
        f["site 99x102 build s"], f["site 99x102 rss MB"] = r[2], r[1]
    for f, r in zip(figures, each(["--scenario", LARGE], repeat)):
        f["large wall s"], f["large site s"], f["large sim s"], f["large rss MB"] = r[0], r[2], r[4], r[1]
        f["large events"] = r[3]
    for f, r3 in zip(figures, each(["--scenario", LARGE] + X3, min(repeat, 2))):
        f["x3 sim s"], f["x3 events"], f["x3 rss MB"] = r3[4], r3[3], r3[1]
        f["x3 exponent"] = math.log(r3[4] / f["large sim s"]) / math.log(3)
        f["x3 events ratio"] = r3[3] / f["large events"]
    python = [sys.executable, os.path.join(HERE, "mmc_heapq.py")]
    *mmc, py = each(["--scenario", MMC], repeat, extra=[python])
    for f, r in zip(figures, mmc):
        customers = int(re.search(r"Visits\s+(\d+)", r[5]).group(1))
        f["mmc wall s"], f["mmc customers"] = r[0], customers
        f["mmc us/customer"] = r[0] / customers * 1e6
    py_customers = int(re.search(r"(\d+) customers", py[5]).group(1))
    py_inner = float(re.search(r"([\d.]+) s in this process", py[5]).group(1))
    return figures, (py[0], py_customers, py_inner)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("--before")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    cols = [("after", a.binary)] + ([("before", a.before)] if a.before else [])
    cols = list(reversed(cols))
    figures, (py_wall, py_customers, py_inner) = measure([b for _, b in cols], a.repeat)
    results = {name: f for (name, _), f in zip(cols, figures)}
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    names = [c[0] for c in cols]
    print("| figure | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for key in results[names[0]]:
        vals = [results[n][key] for n in names]
        fmt = (lambda v: f"{v:,}") if isinstance(vals[0], int) else (lambda v: f"{v:.3f}")
        print(f"| {key} | " + " | ".join(fmt(v) for v in vals) + " |")
    py_us = py_wall / py_customers * 1e6
    print(f"| python heapq M/M/c wall s (in-loop s) | {py_wall:.3f} ({py_inner:.3f}), "
          f"{py_customers} customers, {py_us:.2f} us/customer |")
    for n in names:
        print(f"| {n}: python / fleetpick per customer, whole process | "
              f"{py_us / results[n]['mmc us/customer']:.2f}x |")


if __name__ == "__main__":
    main()
