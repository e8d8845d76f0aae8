#!/usr/bin/python3
"""Run a command and report how busy the machine was with other work meanwhile.

usage: timed.py OUTFILE CMD [ARGS...]

Runs CMD with stdout+stderr to OUTFILE, then prints one line
  <exit status> <wall s> <own cpu s> <others' cpu s> <others' share>
where own cpu is the user+system time of CMD and all its waited-for descendants
(getrusage), others' cpu is the busy time of the whole machine (/proc/stat: user, nice,
system, irq, softirq, steal) minus own cpu, and others' share = others' cpu / (wall x CPUs).
A share near 0 means the timing ran on an otherwise idle machine.
"""
import os
import resource
import subprocess
import sys
import time


def busy_seconds():
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    # user nice system idle iowait irq softirq steal ...
    return (v[0] + v[1] + v[2] + v[5] + v[6] + v[7]) / os.sysconf("SC_CLK_TCK")


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, cmd = sys.argv[1], sys.argv[2:]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    b0, t0 = busy_seconds(), time.monotonic()
    with open(out, "w") as o:
        rc = subprocess.call(cmd, stdout=o, stderr=subprocess.STDOUT)
    t1, b1 = time.monotonic(), busy_seconds()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    own = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    wall = t1 - t0
    others = max(0.0, (b1 - b0) - own)
    share = others / (wall * os.cpu_count()) if wall > 0 else 0.0
    print(f"{rc} {wall:.4f} {own:.3f} {others:.3f} {share:.3f}")


if __name__ == "__main__":
    main()
