#!/usr/bin/env python3
"""Paired wall-clock A/B of two drum builds on the same steps, per pass.

On a shared 2-vCPU machine the host moves the wall clock of a whole run by up
to a third, so the medians of a sitting do not resolve a change of a few per
cent. Two runs made one right after the other are hit alike far more often:
this script runs the two builds back to back in each round (their order
alternating from round to round, so neither always goes first), takes the
ratio B/A of every pass in that round, and prints the median and range of
those ratios. It is how the changes of 2026-12-24 were measured (README,
Speed; benches/SPEED_LOG.md). A change it shows should still be confirmed
by a sitting (benches/peers/sitting.sh) before a figure against the peers is
claimed.

    benches/paired.py [--rounds N] [--steps N] [--threads T] [--from CKPT]
                      [--pause PATTERN] BINARY_A BINARY_B [-- BENCH_ARGS...]

--from defaults to the committed bench-drum state (5000 particles in
established flow); --pause takes a `pgrep -f` pattern of processes to
SIGSTOP while timing (and SIGCONT after), e.g. a niced study lane.
stdout: each round's two wall times, then per pass the median B/A ratio and
its range (below 1: B is faster).
"""
import argparse
import os
import re
import signal
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_FROM = os.path.join(
    HERE, "..", "validation", "reference", "drum", "bench_liggghts_seed1_rot1.5.h5"
)


def bench(binary, args):
    """One `drum bench` run: its wall time and per-pass times [s]."""
    out = subprocess.run(
        [binary, "bench"] + args, capture_output=True, text=True, check=True
    ).stdout
    phases_line = next(l for l in out.splitlines() if "phases [s]:" in l)
    times = {
        name.strip(): float(value)
        for name, value in re.findall(r"([a-z+ ]+) ([0-9.]+)", phases_line.split(":", 1)[1])
    }
    times["whole run"] = float(re.search(r"wall_s=([0-9.]+)", out).group(1))
    return times


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--rounds", type=int, default=8)
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--threads", default="1")
    p.add_argument("--from", dest="ckpt", default=DEFAULT_FROM)
    p.add_argument("--pause", default=None)
    p.add_argument("extra", nargs="*")
    o = p.parse_args()
    args = ["--from", o.ckpt, "--steps", str(o.steps), "--threads", o.threads] + o.extra
    paused = []
    if o.pause:
        found = subprocess.run(["pgrep", "-f", o.pause], capture_output=True, text=True)
        paused = [int(x) for x in found.stdout.split() if int(x) != os.getpid()]
    for pid in paused:
        os.kill(pid, signal.SIGSTOP)
    ratios = {}
    try:
        time.sleep(1 if paused else 0)
        for r in range(o.rounds):
            order = [o.a, o.b] if r % 2 == 0 else [o.b, o.a]
            got = {b: bench(b, args) for b in order}
            a, b = got[o.a], got[o.b]
            print(f"round {r + 1}: A {a['whole run']:.3f} s, B {b['whole run']:.3f} s", flush=True)
            for name, t in a.items():
                # (A pass that takes no time, e.g. the sweep when dry, has no
                # ratio; nor has one that only one of the builds reports, e.g.
                # the fused gather+kick+drift of builds since 7dfb321.)
                if t > 0.002 and name in b:
                    ratios.setdefault(name, []).append(b[name] / t)
    finally:
        for pid in paused:
            os.kill(pid, signal.SIGCONT)
    print(f"B/A per pass over {o.rounds} paired rounds ({o.steps} steps, {o.threads} thread(s)):")
    for name, v in ratios.items():
        print(f"  {name:20s} median {statistics.median(v):.3f}  range {min(v):.3f}-{max(v):.3f}")


if __name__ == "__main__":
    sys.exit(main())
