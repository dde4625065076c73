#!/usr/bin/env python3
"""Plain integration from Python: gravity + drag, libparticle against numpy (in place),
numba, taichi (CPU) and warp (CPU), in one process, alternated (issue 23, item 4).

    python tools/bench/peers/integration.py                 # N = 1e4 and 1e6, every peer
    python tools/bench/peers/integration.py --quick         # libparticle and numpy only, tiny N
    python tools/bench/peers/integration.py --json out.json

Scene (bench_core.c's, docs/benchmarks.md): N particles, random positions in a 10 m box,
velocities with components up to 1 m/s, masses 0.5-1.5 kg (seeded), a = g - kd v / m
with g = (0, -9.81, 0) and kd = 0.1 kg/s, symplectic Euler (v += dt a; x += dt v),
dt = 1/60 s, 100 steps per run, double precision, one thread everywhere. Every code is
called once per step from a Python loop (the way a user drives a simulation) and writes
its state in place; each is run once to warm up (JIT compilation), then the codes take
turns, `--reps` rounds, and the best time per code counts. At the end every code's state
is compared with libparticle's.
"""
import argparse
import sys
import os

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import lp, header, load, wall, ratio, fmt, save  # noqa: E402

G = (0.0, -9.81, 0.0)
KD = 0.1
DT = 1.0 / 60.0
STEPS = 100

MATCHED = [
    "the same initial state (seeded), AoS (n, 3) float64 arrays for x and v, 1/m per particle",
    "the same update, written in the same order as the library's folded symplectic Euler: "
    "v += dt (g + (1/m) (-(kd v))); x += dt v (the library folds gravity and drag into its "
    "integrator pass)",
    "one thread everywhere: taichi with cpu_max_num_threads=1, numba without parallel=True, "
    "warp on its CPU device (which runs a launch on one thread); libparticle is single-threaded",
    "no fast math: numba fastmath=False, taichi fast_math=False; warp's CPU code is built by "
    "its own compiler with its defaults",
    "one call per step from Python, 100 steps per timed run, best of the alternated rounds",
]
UNMATCHED = [
    "libparticle checks every step's state for non-finite values when its guard is on "
    "(the default, a rollback on failure): shown as its own row; the peers have no such check",
    "taichi and warp keep their state in their own fields/arrays (copied in once, untimed); "
    "numpy, numba and libparticle work on numpy-visible memory",
]


def initial(n, seed=7):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 10, size=(n, 3))
    v = rng.uniform(-1, 1, size=(n, 3))
    m = rng.uniform(0.5, 1.5, size=n)
    return x, v, m


# ---- the codes: each make_* returns (run_100_steps, state) ---------------------------
def make_libparticle(x, v, m, guard):
    w = lp.World(integrator="symplectic_euler", capacity=len(m), guard=guard)
    w.add(lp.Gravity(G))
    w.add(lp.Drag(KD))
    w.spawn(x, vel=v, mass=m)
    step = w.step

    def run():
        for _ in range(STEPS):
            step(DT)
    return run, lambda: (np.array(w.pos), np.array(w.vel))


def make_numpy(x, v, m):
    x = x.copy()
    v = v.copy()
    im = (1.0 / m)[:, None]
    g = np.array(G)
    tmp = np.empty_like(v)

    def run():
        for _ in range(STEPS):
            np.multiply(v, KD, out=tmp)
            np.negative(tmp, out=tmp)
            np.multiply(tmp, im, out=tmp)
            np.add(tmp, g, out=tmp)
            np.multiply(tmp, DT, out=tmp)
            np.add(v, tmp, out=v)
            np.multiply(v, DT, out=tmp)
            np.add(x, tmp, out=x)
    return run, lambda: (x, v)


def make_numba(x, v, m):
    import numba

    @numba.njit(fastmath=False, cache=False)
    def step(x, v, im, gx, gy, gz, kd, h):
        for i in range(x.shape[0]):
            w = im[i]
            v[i, 0] += h * (gx + w * -(kd * v[i, 0]))
            v[i, 1] += h * (gy + w * -(kd * v[i, 1]))
            v[i, 2] += h * (gz + w * -(kd * v[i, 2]))
            x[i, 0] += h * v[i, 0]
            x[i, 1] += h * v[i, 1]
            x[i, 2] += h * v[i, 2]

    x = x.copy()
    v = v.copy()
    im = 1.0 / m

    def run():
        for _ in range(STEPS):
            step(x, v, im, G[0], G[1], G[2], KD, DT)
    return run, lambda: (x, v)


_TI = {}


def make_taichi(x, v, m):
    import taichi as ti
    if not _TI:
        ti.init(arch=ti.cpu, default_fp=ti.f64, cpu_max_num_threads=1, fast_math=False,
                log_level=ti.WARN)
        _TI["ti"] = ti
    n = len(m)
    X = ti.Vector.field(3, ti.f64, shape=n)
    V = ti.Vector.field(3, ti.f64, shape=n)
    IM = ti.field(ti.f64, shape=n)
    X.from_numpy(x)
    V.from_numpy(v)
    IM.from_numpy(1.0 / m)
    g = ti.Vector(list(G), dt=ti.f64)

    @ti.kernel
    def step(h: ti.f64, kd: ti.f64):
        for i in X:
            w = IM[i]
            V[i] += h * (g + w * -(kd * V[i]))
            X[i] += h * V[i]

    def run():
        for _ in range(STEPS):
            step(DT, KD)
        ti.sync()
    return run, lambda: (X.to_numpy(), V.to_numpy())


_WP = {}


def make_warp(x, v, m):
    import warp as wp
    if not _WP:
        wp.config.quiet = True
        wp.init()

        @wp.kernel
        def step(X: wp.array(dtype=wp.vec3d), V: wp.array(dtype=wp.vec3d),
                 IM: wp.array(dtype=wp.float64), g: wp.vec3d, kd: wp.float64, h: wp.float64):
            i = wp.tid()
            w = IM[i]
            V[i] = V[i] + h * (g + w * -(kd * V[i]))
            X[i] = X[i] + h * V[i]
        _WP["step"] = step
    step = _WP["step"]
    X = wp.array(x, dtype=wp.vec3d, device="cpu")
    V = wp.array(v, dtype=wp.vec3d, device="cpu")
    IM = wp.array(1.0 / m, dtype=wp.float64, device="cpu")
    g = wp.vec3d(*G)
    kd = wp.float64(KD)
    h = wp.float64(DT)
    n = len(m)

    def run():
        for _ in range(STEPS):
            wp.launch(step, dim=n, inputs=[X, V, IM, g, kd, h], device="cpu")
        wp.synchronize_device("cpu")
    return run, lambda: (X.numpy(), V.numpy())


def bench(n, reps, peers):
    x0, v0, m = initial(n)
    codes = [("libparticle", lambda: make_libparticle(x0, v0, m, False)),
             ("libparticle, guard on", lambda: make_libparticle(x0, v0, m, True)),
             ("numpy in place", lambda: make_numpy(x0, v0, m))]
    if peers:
        codes += [("numba", lambda: make_numba(x0, v0, m)),
                  ("taichi (CPU, 1 thread)", lambda: make_taichi(x0, v0, m)),
                  ("warp (CPU)", lambda: make_warp(x0, v0, m))]
    runs, states, best = {}, {}, {}
    for name, make in codes:
        run, state = make()
        run()  # warm-up: JIT, page faults
        runs[name], states[name], best[name] = run, state, float("inf")
    for _ in range(reps):
        for name in runs:
            t0 = wall()
            runs[name]()
            best[name] = min(best[name], wall() - t0)
    # every code has now done reps + 1 runs from the same start: compare the states
    ref = states["libparticle"]()
    rows = []
    for name in runs:
        xs, vs = states[name]()
        diff = max(float(np.max(np.abs(xs - ref[0]) / (1 + np.abs(ref[0])))),
                   float(np.max(np.abs(vs - ref[1]) / (1 + np.abs(ref[1])))))
        rows.append({"code": name, "n": n, "seconds": best[name],
                     "psps": n * STEPS / best[name], "diff": diff})
    lib_t = best["libparticle"]
    for r in rows:
        r["ratio"] = ratio(r["seconds"], lib_t)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny N, libparticle and numpy only")
    ap.add_argument("--sizes", default="10000,1000000")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    sizes = [1000] if a.quick else [int(s) for s in a.sizes.split(",")]
    reps = 1 if a.quick else a.reps
    header("Plain integration: gravity + drag, symplectic Euler, %d steps, from Python" % STEPS,
           MATCHED, UNMATCHED)
    load0 = load()
    rows = []
    for n in sizes:
        rows += bench(n, reps if n < 10 ** 6 else max(2, reps // 2), peers=not a.quick)
    print("\n| code | N | best s / 100 steps | particle-steps/s | peer time / libparticle time "
          "| max state diff vs libparticle |")
    print("|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print("| %s | %.0e | %.4g | %.3g | %s | %.1e |" % (r["code"], r["n"], r["seconds"],
              r["psps"], fmt(r["ratio"], "%.2f"), r["diff"]))
    print("load average at end:", load())
    save(a.json, {"problem": "integration", "rows": rows, "load_start": load0,
                  "matched": MATCHED, "unmatched": UNMATCHED})
    # double: the codes agree to round-off (bit for bit here); a float build of libparticle
    # (make test PRECISION=float runs --quick) holds its state in single precision
    tol = 1e-9 if lp.PRECISION == "double" else 1e-4
    bad = [r for r in rows if not r["diff"] < tol]
    if bad:
        print("FAILED: states differ:", [(r["code"], r["diff"]) for r in bad])
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
