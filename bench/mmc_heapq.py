#!/usr/bin/env python3
"""A plain M/M/c simulation with a heapq event list: the reference that
fleetpick's M/M/c scenario (bench/scenarios/mmc.yaml) is timed against
(docs/benchmarks.md). Two events per customer: arrival and departure; FIFO.

Usage: bench/mmc_heapq.py [--rate-per-hour 540] [--servers 10]
                          [--mean-service-s 60] [--hours 168] [--seed 1]
Prints the customers served, the mean wait in queue (with the Erlang-C
value), and this process's own wall time per customer.
"""
import argparse
import heapq
import math
import random
import time

start = time.perf_counter()
parser = argparse.ArgumentParser()
parser.add_argument("--rate-per-hour", type=float, default=540.0)
parser.add_argument("--servers", type=int, default=10)
parser.add_argument("--mean-service-s", type=float, default=60.0)
parser.add_argument("--hours", type=float, default=168.0)
parser.add_argument("--seed", type=int, default=1)
args = parser.parse_args()

rng = random.Random(args.seed)
lam = args.rate_per_hour / 3600.0
mu = 1.0 / args.mean_service_s
c = args.servers
horizon = args.hours * 3600.0

ARRIVAL, DEPARTURE = 0, 1
events = [(rng.expovariate(lam), ARRIVAL)]
queue = []  # arrival times of waiting customers, FIFO from head
head = 0
busy = 0
served = 0
total_wait = 0.0
while events:
    t, kind = heapq.heappop(events)
    if t >= horizon:
        break
    if kind == ARRIVAL:
        heapq.heappush(events, (t + rng.expovariate(lam), ARRIVAL))
        if busy < c:
            busy += 1
            served += 1
            heapq.heappush(events, (t + rng.expovariate(mu), DEPARTURE))
        else:
            queue.append(t)
    else:
        if head < len(queue):
            total_wait += t - queue[head]
            head += 1
            served += 1
            heapq.heappush(events, (t + rng.expovariate(mu), DEPARTURE))
        else:
            busy -= 1

# Erlang C: probability of waiting, then Wq = C / (c mu - lam).
a = lam / mu
rho = a / c
term = sum(a**k / math.factorial(k) for k in range(c))
last = a**c / math.factorial(c) / (1 - rho)
erlang_c = last / (term + last)
wq = erlang_c / (c * mu - lam)
wall = time.perf_counter() - start
print(f"mmc_heapq: M/M/{c}, rho {rho:.3f}, {args.hours:g} h: {served} customers, "
      f"mean wait {total_wait / max(served, 1):.2f} s (Erlang C {wq:.2f} s)")
print(f"mmc_heapq: {wall:.3f} s in this process, {wall / max(served, 1) * 1e6:.2f} us per customer")
