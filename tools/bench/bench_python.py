"""Benchmark: the step driven from Python against the same C call made directly.

Scene (issue 2, item 7): N = 1e4 and 1e6 particles, gravity + drag, symplectic Euler,
100 steps of 1 ms. For each N, in the same process and on the same world:

  * ``w.step(dt)``               the Python method (argument checks, lock, status check)
  * ``lib.ps_world_step(...)``   the C function called directly through cffi
  * ``w.run(100, dt)``           the Python loop moved into one call

particle-steps/s is N * steps / seconds (best of --repeat runs), and the ratio is
time(w.step) / time(C call): the cost of the Python layer (goal: within 1.1x).
Run with the guard off (the speed goal) and on. Prints a markdown table.

    python tools/bench/bench_python.py [--steps 100] [--repeat 3] [--sizes 10000,1000000]
"""
import argparse
import sys
import time

import numpy as np

import libparticle as lp
from libparticle import lib


def make_world(n, guard):
    w = lp.World(integrator="symplectic_euler", capacity=n, guard=guard)
    w.add(lp.Gravity())
    w.add(lp.Drag(0.1))
    rng = np.random.default_rng(1)
    w.spawn(rng.normal(size=(n, 3)), vel=rng.normal(size=(n, 3)))
    return w


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bench(n, steps, repeat, guard, dt=1e-3):
    w = make_world(n, guard)
    cw = w._cw  # the C world, without the lock: this benchmark has one thread
    step = w.step
    c_step = lib.ps_world_step

    def py_steps():
        for _ in range(steps):
            step(dt)

    def c_steps():
        for _ in range(steps):
            if c_step(cw, dt, 0) != 0:
                raise RuntimeError("ps_world_step failed")

    def run():
        w.run(steps, dt)

    py_steps()  # warm-up: caches, page faults, the plan
    res = {}
    # interleave the variants so that machine noise hits them alike
    t = {"py": [], "c": [], "run": []}
    for _ in range(repeat):
        t["c"].append(best(c_steps, 1))
        t["py"].append(best(py_steps, 1))
        t["run"].append(best(run, 1))
    for k, v in t.items():
        res[k] = n * steps / min(v)
    res["ratio"] = min(t["py"]) / min(t["c"])
    res["run_ratio"] = min(t["run"]) / min(t["c"])
    return res


def overhead(calls=20000, repeat=5, dt=1e-3):
    """Microseconds per call of w.step and of the direct C call on an empty world: the
    Python layer's fixed cost, free of memory-bandwidth noise."""
    w = lp.World(integrator="symplectic_euler")
    cw, step, c_step = w._cw, w.step, lib.ps_world_step

    def py():
        for _ in range(calls):
            step(dt)

    def c():
        for _ in range(calls):
            c_step(cw, dt, 0)
    tp = min(best(py, 1) for _ in range(repeat))
    tc = min(best(c, 1) for _ in range(repeat))
    return 1e6 * tp / calls, 1e6 * tc / calls


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sizes", default="10000,1000000")
    args = ap.parse_args(argv)
    sizes = [int(float(s)) for s in args.sizes.split(",")]
    print("libparticle Python binding benchmark: gravity + drag, symplectic Euler, "
          "%d steps, %s build, best of %d" % (args.steps, lp.PRECISION, args.repeat))
    print()
    print("| N | guard | w.step (particle-steps/s) | C call ps_world_step | w.step / C time "
          "| w.run(%d) | w.run / C time |" % args.steps)
    print("|---:|:---:|---:|---:|---:|---:|---:|")
    for n in sizes:
        for guard in (False, True):
            r = bench(n, args.steps, args.repeat, guard)
            print("| %.0e | %s | %.3g | %.3g | %.3f | %.3g | %.3f |"
                  % (n, "on" if guard else "off", r["py"], r["c"], r["ratio"], r["run"],
                     r["run_ratio"]))
            sys.stdout.flush()
    py_us, c_us = overhead()
    print()
    print("Fixed cost per call on an empty world: w.step %.2f us, C call %.2f us "
          "(the Python layer adds %.2f us per step)" % (py_us, c_us, py_us - c_us))
    return 0


if __name__ == "__main__":
    sys.exit(main())
