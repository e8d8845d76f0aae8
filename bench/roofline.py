#!/usr/bin/env python3
"""Roofline table of the step's kernels (docs/performance.md, "Roofline").

usage: K='forces|adams_predict_correct|adams_ahead|max_displacement|step_default|rebuild'
       build/bin/jamdem_bench --benchmark_filter="^machine/|^simd:avx512/t1/($K)/N:(1000|100000)/" \
           --benchmark_repetitions=5 --benchmark_format=json --benchmark_out=roof.json 2>state.txt
       /usr/bin/python3 bench/roofline.py roof.json [--state-log state.txt] [--backend simd:avx512/t1]

The floating-point operations and bytes per particle-step are counted from the kernels'
code (this VM has no hardware counters): the counts per list pair, per contact, per
particle and per wall contact are written below, each with the code it comes from, and
multiplied by the list pairs and contacts per particle that the benchmarks report
(counters list_pairs, contacts) and by the wall contacts the benchmark prints when it
prepares its state (--state-log: its stderr; else the counts of docs/performance.md,
"The benchmark state"). Time per particle-step: the fastest repetition of each kernel
benchmark; peaks: the highest rate over the repetitions of each machine/ benchmark.

How operations are counted, per lane (one pair, contact or particle):
  flops  add, sub, mul, div, sqrt: 1 each (no FMA: the build has -ffp-contract=off);
  other  compare, select (blend), abs, negation: vector instructions on doubles that are
         not flops (listed apart, and part of the instruction estimate);
  bytes  "compulsory": each element of an array the kernel touches, once per step, 8 B a
         double, 4 B an index, 1 B a flag, twice if it is read and written (what has to
         come from L2, L3 or DRAM when nothing stays in cache between steps);
         "issued": every load and store the code executes, gathered elements one by one,
         plus the stage buffers of the pair kernel (256-pair chunks, in L1).
  instr  an estimate of all instructions (vector, scalar, loads, stores, mask moves,
         permutes, gathers, loop control) from the code and its AVX-512 disassembly.
"""
import argparse
import json
import re
import sys
from collections import defaultdict

CLOCK_GHZ_DEFAULT = 2.096  # nominal: Google Benchmark's mhz_per_cpu here, without machine/clock
WALL_CONTACTS = {1000: 84, 10000: 245, 100000: 802}  # docs/performance.md, "The benchmark state"


def part(flops=0.0, other=0.0, compulsory=0.0, issued=0.0, stage=0.0, instr=0.0):
    return dict(flops=flops, other=other, compulsory=compulsory, issued=issued, stage=stage, instr=instr)


# ---- counts per unit, from the code at commit 558e240 ----
# Pair kernel (backends/lanes/lane_kernels_impl.hpp, Impl::pair_forces_t), general variant
# (friction, damping, two sizes), advancing u^t, one thread (no boundary slots).
PAIR = {
    # pass 1, stage_touching (l. 137-192), every list pair: dx, dy (2 sub); pair_reach
    # (kernels/contact_law.hpp l. 148): r2 = dx dx + dy dy, rsum = .5 di + .5 dj, r2 < rsum^2
    # (5 mul, 2 add, 1 compare). Loads: pi, pj (4 B each), x, y, d of i and j (48 B, by
    # window loads or gathers); stores: active (1 B). After pass 2, store_ut writes u^t
    # back for every pair (8 B; the stage's new values expanded, 0 where not touching:
    # one stage load, expand and store per 8 pairs, 8 B of stage per pair). Stage: k, i,
    # j, dx, dy, di, dj, r2 compressed (64 B per touching pair, counted under "contact").
    # Instructions: the loop of the AVX-512 build (objdump of lanes_avx512.cpp.o,
    # pair_forces_t<Features<true, true, true>>) spans 136 to 174 instructions per 8 pairs
    # with both fetch paths (windows, gathers) and the compaction (8 vcompress + 8 stores):
    # 9 flops among them; about 130 on one path, so 16 per pair (the u^t write-back adds
    # about as many as the load-select-store of u^t it replaced).
    "pass1 per list pair": ("pair", part(flops=9, other=1, compulsory=4 + 4 + 1 + 8 + 8,
                                         issued=8 + 48 + 1 + 8, stage=8, instr=16)),
    # pass 1's compaction of a touching pair (l. 176-189): 64 B into the stage (its
    # instructions are in the pass-1 loop above).
    "pass1 compaction per contact": ("contact", part(stage=64)),
    # pass 2, law_staged (l. 196-245), per touching pair: rsum (2 mul, 1 add);
    # pair_normal (contact_law.hpp l. 162): sqrt, r > 0, select, 1 div, 2 mul, 2 select,
    # 1 sub; spin = (di wi + dj wj) .5 (3 mul, 1 add); dvx, dvy (2 sub); .5 di, .5 dj
    # (2 mul); contact_law (contact_law.hpp l. 83-134, literal slip, no clamp): 16 mul,
    # 8 add/sub, 5 negations, 2 abs, 2 compares, 2 selects. Total 40 flops (25 mul, 13
    # add/sub, 1 sqrt, 1 div), 15 other. Loads: vx, vy, w of i and j (48 B), u^t by list
    # position (8 B); stage: 8 values in (64 B), 5 out (fx, fy, ti, tj, u: 40 B).
    # Instructions: the loop (objdump of law_staged<Features<true, true, true>>) spans 166
    # to 194 instructions per 8 contacts, both fetch paths included (42 to 46 vector
    # add/sub/mul/sqrt/div, 8 compare/blend/logic, 2 to 7 gathers, 2 to 10 permutes);
    # about 150 on one path, so 19 per contact.
    "pass2 law per contact": ("contact", part(flops=40, other=15, compulsory=8, issued=56, stage=104,
                                              instr=19)),
    # pass 3, the ordered scatter (l. 278-306), per touching pair, scalar: 3 adds into the
    # first member's registers, fx[j] -= , fy[j] -= , tq[j] += (3 add/sub, 3 loads, 3
    # stores); stage: i, j, fx, fy, ti, tj read (48 B). Instructions: 2 index loads, compare
    # and branch on i, 3 adds with memory operand, 3 x (load, sub with memory operand,
    # store), loop (3): about 19 (u^t no longer goes through this loop: pass 1, store_ut).
    "pass3 scatter per contact": ("contact", part(flops=6, issued=48, stage=48, instr=27)),
    # pass 3, per first member with contacts (about one per particle): 3 loads and 3 stores
    # of fx, fy, tq[i] (48 B), about 8 instructions. zero_forces
    # (backends/parallel_backend.cpp, forces): 3 stores (24 B, vector fill, 0.5 instr).
    # Compulsory per particle for the pair kernel: x, y, d, vx, vy, w read (48 B); fx, fy,
    # tq read and written (48 B).
    "pass3 first members and zeroing per particle": ("particle", part(compulsory=96, issued=48 + 24,
                                                                       instr=8.5)),
    # walls_t / stage_walls (l. 339-433), per particle: x, y, d loads (24 B), .5 d (1 mul),
    # 4 wall distances (4 sub), half_d - dist > 0 (4 sub, 4 compares, 4 mask ands), the
    # flags of untouched walls (4 x 1 B). About 45 instructions per 8 particles.
    "walls per particle": ("particle", part(flops=9, other=4, compulsory=4, issued=24 + 4, instr=6)),
    # per wall contact (its block of 8 slots): vx, vy, w loaded for the block, u^t of the
    # wall loaded and stored (5 x 64 B), flags stored (8 B); spin (2 mul), the law (16 mul,
    # 8 add/sub, 9 other), 3 adds in pass 3; stage: 7 entries in, 4 out, and 6 compressions.
    # About 40 vector and 15 scalar instructions for the block, the law vector shared.
    "walls per wall contact": ("wall", part(flops=29, other=9, compulsory=16, issued=5 * 64 + 8 + 32,
                                            stage=88, instr=60)),
}


def adams(m):
    """Adams predict and correct of order m (kernels/element_loops.hpp, adams_predict
    l. 137-156, adams_correct l. 160-181; kernels/integrators.hpp l. 52-65), all 6
    quantities (rotation on), per particle.
    predict, per quantity: AB sum (m mul, m-1 add) and y0 + dt acc (1 mul, 1 add): 2m+1
      flops; loads y and m stored derivatives, stores y0 and y: 8 (m + 3) B.
    correct, per quantity: derivative (x, y, theta: vx, vy, w; vx, vy, w: f/m, 1 mul, 2
      loads), AM sum (m+1 mul, m add), y0 + dt acc (1 mul, 1 add): 2m+3 flops (+1);
      loads derivative (1 or 2), m stored, y0; stores y and the new stored derivative.
    Instructions: one vector instruction per 8-lane load, store and flop, 2 per vector for
    the loop, over 8 lanes."""
    pred_f, pred_b = 6 * (2 * m + 1), 6 * 8 * (m + 3)
    corr_f = 6 * (2 * m + 3) + 3
    corr_b = 6 * 8 * (1 + m + 1 + 2) + 3 * 8
    vec = (pred_f + pred_b / 8 + corr_f + corr_b / 8 + 2 * 12) / 8
    return part(flops=pred_f + corr_f, compulsory=pred_b + corr_b, issued=pred_b + corr_b, instr=vec)


def adams_ahead(m):
    """Adams at its full order as a step runs it: the corrector that also predicts the next
    step (kernels/element_loops.hpp, correct_pass<true>; the next step's predictor phase
    only exchanges buffers, backends/backend.cpp Backend::predict). Per quantity: the
    corrector's flops and bytes as in adams(m), then the AB sum on the values in registers
    (2m+1 flops) and one store of y_p (8 B); no y0 store, no second read of y and the ring."""
    pred_f = 6 * (2 * m + 1)
    corr_f = 6 * (2 * m + 3) + 3
    b = 6 * 8 * (1 + m + 1 + 2) + 3 * 8 + 6 * 8
    vec = (pred_f + corr_f + b / 8 + 2 * 6) / 8
    return part(flops=pred_f + corr_f, compulsory=b, issued=b, instr=vec)


# max_disp2 (kernels/element_loops.hpp l. 51-74): loads x, y, x_ref, y_ref (32 B), 2 sub,
# 2 mul, 1 add (5 flops), 2 compares and 1 select; 13 instructions per 8 particles.
MAX_DISP = part(flops=5, other=3, compulsory=32, issued=32, instr=13 / 8)


def per_particle(parts, units):
    tot = defaultdict(float)
    for unit, p in parts:
        for k, v in p.items():
            tot[k] += v * units[unit]
    return tot


def add(*ps):
    tot = defaultdict(float)
    for p in ps:
        for k, v in p.items():
            tot[k] += v
    return tot


def load_runs(paths):
    """Per run_name, over all the files: the individual repetitions (or, where only
    aggregates were kept, the min aggregate for time and the max for rates)."""
    runs, aggs, context = defaultdict(list), defaultdict(dict), {}
    for path in paths:
        data = json.load(open(path))
        context = context or data.get("context", {})
        add_runs(data, runs, aggs)
    return context, runs, aggs


def add_runs(data, runs, aggs):
    for b in data["benchmarks"]:
        name = b["run_name"].removesuffix("/real_time")  # (UseRealTime adds it)
        if b.get("run_type") == "aggregate":
            aggs[name][b["aggregate_name"]] = b
        elif not b.get("error_occurred"):
            runs[name].append(b)


def fastest(runs, aggs, name):
    if runs.get(name):
        return min(runs[name], key=lambda b: b["real_time"])
    return aggs.get(name, {}).get("min")


def peak(runs, aggs, name, counter):
    if runs.get(name):
        return max(b[counter] for b in runs[name])
    a = aggs.get(name, {}).get("max")
    return a[counter] if a else None


def seconds(b):
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b.get("time_unit", "ns")]
    return b["real_time"] * scale


def wall_contacts(path):
    found = dict(WALL_CONTACTS)
    if path:
        for line in open(path):
            m = re.search(r"dense state N=(\d+) seed=1\b.* (\d+) wall contacts", line)
            if m:
                found[int(m.group(1))] = int(m.group(2))
    return found


# Where the data of a step comes from: at N = 1e3 the step's arrays (about 300 KB: 27
# per-particle arrays of doubles, the list, the wall flags and u^t) fit in L2 and not in
# L1; at 1e4 (3 MB) in L3; at 1e5 (about 30 MB with the order-3 history) still in L3:
# this Zen 5 EPYC has 32 MB of L3 per CCD, and the Adams kernels and the list check at
# 1e5 stream faster than the DRAM peak (the L3 peak is measured at 8 MB). At 1e6, DRAM.
LEVEL = {1000: "L2", 10000: "L3", 100000: "L3", 1000000: "DRAM"}
LEVEL_KB = {"L1": 16, "L2": 512, "L3": 8 * 1024, "DRAM": 256 * 1024}


def machine_peaks(runs, aggs):
    pk = {"fp": peak(runs, aggs, "machine/fp/mul_add", "flops_per_second"),
          "sqrt": peak(runs, aggs, "machine/fp/sqrt", "lane_ops_per_second"),
          "div": peak(runs, aggs, "machine/fp/div", "lane_ops_per_second")}
    for level, kb in LEVEL_KB.items():
        for stream in ("read", "triad"):
            pk[f"{stream} {level}"] = peak(runs, aggs, f"machine/bw/{stream}/KB:{kb}", "bytes_per_second")
        pk[level] = max(pk[f"read {level}"] or 0, pk[f"triad {level}"] or 0) or None
    missing = [k for k, v in pk.items() if v is None]
    if missing:
        sys.exit(f"roofline.py: no machine peak for {', '.join(missing)} (run the machine/ benchmarks)")
    return pk


def kernel_counts(kernel, units):
    forces = per_particle(PAIR.values(), units)
    return {"forces": forces,
            "adams_predict_correct": adams(3),
            "adams_ahead": adams_ahead(3),
            "max_displacement": MAX_DISP,
            "step_default": add(adams_ahead(1), MAX_DISP, forces)}[kernel]


LABEL = {"forces": "forces (zero, pairs, walls)", "adams_predict_correct": "Adams predict + correct, order 3",
         "adams_ahead": "Adams correct + next prediction, order 3 (as a step runs it)",
         "max_displacement": "list check (max displacement)", "step_default": "step_default (adams-1, all of it)"}


def bound(frac, ipc):
    name, f = max(frac.items(), key=lambda kv: kv[1])
    if f >= 0.5:  # a stream of a dozen arrays reaches about 0.6 to 0.85 of a 2- or 3-stream peak
        return f"{name} ({f:.2f} of peak)"
    return f"no peak: {name} at {f:.2f}; {ipc:.1f} instructions/cycle"


def units_of(b, n, walls):
    """Units per particle: list pairs and contacts (the benchmark's counters), wall contacts."""
    return {"particle": 1.0, "pair": b["list_pairs"] / n, "contact": b["contacts"] / n, "wall": walls / n}


def row(kernel, n, b, pk, walls, clock_ghz, t_forces=None):
    units = units_of(b, n, walls)
    c = kernel_counts(kernel, units)
    t = seconds(b) / n  # seconds per particle-step
    cycles = t * clock_ghz * 1e9
    level = LEVEL.get(n, "DRAM")
    gflops, gbs, l1 = c["flops"] / t, c["compulsory"] / t, (c["issued"] + c["stage"]) / t
    frac = {"FP": gflops / pk["fp"], f"{level} bandwidth": gbs / pk[level], "L1 bandwidth": l1 / pk["L1"]}
    if kernel in ("forces", "step_default"):  # one sqrt and one division per contact
        frac["sqrt+div"] = units["contact"] * (1 / pk["sqrt"] + 1 / pk["div"]) / t
    ipc = c["instr"] / cycles
    cells = [LABEL[kernel], f"{n:.0e}", f"{c['flops']:.0f}",
             f"{c['compulsory']:.0f} / {c['issued'] + c['stage']:.0f}",
             f"{c['flops'] / c['compulsory']:.2f}", f"{t * 1e9:.2f} / {cycles:.1f}",
             f"{gflops / 1e9:.2f} / {gbs / 1e9:.1f} / {l1 / 1e9:.1f}",
             f"{pk['fp'] / 1e9:.1f} / {level} {pk[level] / 1e9:.1f} / L1 {pk['L1'] / 1e9:.0f}",
             " / ".join(f"{frac[k]:.3f}" for k in ("FP", f"{level} bandwidth", "L1 bandwidth"))
             + (f" / {frac['sqrt+div']:.2f}" if "sqrt+div" in frac else ""),
             f"{c['instr']:.0f} ({ipc:.1f}/cycle)",
             f"its kernels; forces {t_forces / seconds(b):.0%} of the time" if t_forces else bound(frac, ipc)]
    return "| " + " | ".join(cells) + " |"


def parts_table(runs, aggs, backend, sizes, walls):
    """The pair and wall kernels' parts, per particle-step, from the forces benchmark."""
    found = [(n, b) for n in sizes if (b := fastest(runs, aggs, f"{backend}/forces/N:{n}"))]
    print("| part of forces | " + " | ".join(f"N = {n:.0e}: flops / bytes issued / instructions" for n, _ in found)
          + " |")
    print("|---" * (1 + len(found)) + "|")
    for name, (unit, p) in PAIR.items():
        cells = []
        for n, b in found:
            u = units_of(b, n, walls.get(n, 0))
            cells.append(f"{p['flops'] * u[unit]:.0f} / {(p['issued'] + p['stage']) * u[unit]:.0f} / "
                         f"{p['instr'] * u[unit]:.0f}")
        print(f"| {name} | " + " | ".join(cells) + " |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("json", nargs="+", help="benchmark results (several: peaks and kernels from separate runs)")
    ap.add_argument("--state-log", help="jamdem_bench's stderr (the dense states' wall contacts)")
    ap.add_argument("--backend", default="simd:avx512/t1")
    a = ap.parse_args()
    context, runs, aggs = load_runs(a.json)
    pk = machine_peaks(runs, aggs)
    # cycles: the measured clock (machine/clock), else the nominal one of the JSON's context
    clock = peak(runs, aggs, "machine/clock", "cycles_per_second")
    clock_ghz = clock / 1e9 if clock else context.get("mhz_per_cpu", CLOCK_GHZ_DEFAULT * 1e3) / 1e3
    walls = wall_contacts(a.state_log)
    print(f"Peaks, clock {clock_ghz:.2f} GHz ({'measured' if clock else 'nominal'}): "
          f"mul+add {pk['fp'] / 1e9:.1f} GFLOP/s "
          f"({pk['fp'] / clock_ghz / 1e9:.1f} flops/cycle), sqrt {pk['sqrt'] / 1e9:.2f} G/s, "
          f"div {pk['div'] / 1e9:.2f} G/s (lanes)")
    print()
    print("| level | working set | read GB/s | triad GB/s | bytes/cycle (best) |")
    print("|---|---|---|---|---|")
    for level, kb in LEVEL_KB.items():
        print(f"| {level} | {kb} KB | {pk['read ' + level] / 1e9:.1f} | {pk['triad ' + level] / 1e9:.1f} | "
              f"{pk[level] / clock_ghz / 1e9:.1f} |")
    print()
    print("| kernel | N | flops/p-s | bytes/p-s compulsory / issued | flops/byte | ns / cycles per p-s "
          "| achieved GFLOP/s / GB/s compulsory / GB/s issued | peak GFLOP/s / level GB/s / L1 GB/s "
          "| fraction FP / level / L1 (/ sqrt+div) | instructions/p-s (est.) | what bounds it |")
    print("|---" * 11 + "|")
    rows = 0
    sizes = sorted({int(m.group(1)) for name in runs.keys() | aggs.keys()
                    if (m := re.match(re.escape(a.backend) + r"/\w+/N:(\d+)$", name))})
    for n in sizes:
        for kernel in ("forces", "adams_predict_correct", "adams_ahead", "max_displacement", "step_default"):
            b = fastest(runs, aggs, f"{a.backend}/{kernel}/N:{n}")
            f = fastest(runs, aggs, f"{a.backend}/forces/N:{n}") if kernel == "step_default" else None
            if b:
                print(row(kernel, n, b, pk, walls.get(n, 0), clock_ghz, seconds(f) if f else None))
                rows += 1
    if rows == 0:
        sys.exit(f"roofline.py: no {a.backend} kernel benchmark in {' '.join(a.json)}")
    print()
    parts_table(runs, aggs, a.backend, sizes, walls)
    print()
    for n in sizes:  # the list builds inside step_default: timed in the step, not counted above
        s = fastest(runs, aggs, f"{a.backend}/step_default/N:{n}")
        r = fastest(runs, aggs, f"{a.backend}/rebuild/N:{n}")
        if s and r:
            share = s["list_builds_per_step"] * seconds(r) / seconds(s)
            print(f"N = {n:.0e}: {s['list_builds_per_step']:.4f} list builds per step_default step, "
                  f"{share * 100:.1f} % of its time (not in the counts)")


if __name__ == "__main__":
    main()
