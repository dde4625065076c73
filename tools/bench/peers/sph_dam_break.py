#!/usr/bin/env python3
"""SPH: PySPH's dam_break_2d example against libparticle's lp.Fluid on the same dam break
(issue 23, item 1).

    python tools/bench/peers/sph_dam_break.py                # both codes, to T = 3.4
    python tools/bench/peers/sph_dam_break.py --quick        # libparticle only, coarse, short
    python tools/bench/peers/sph_dam_break.py --json out.json --plot fronts.png

The case is the one of PySPH's pysph/examples/dam_break_2d.py with its default scheme
(WCSPH): a water column 1 m wide and 2 m high against the left wall of a 4 m x 4 m tank,
fluid spacing from get_2d_block (34 x 67 particles, 1/33 m and 2/66 m apart, shifted by
dx), 4 layers of wall particles on the dx = 0.03 m lattice (get_2d_tank), m = dx^2 rho0
for every particle, h = 1.3 dx, the Wendland C2 kernel (PySPH's WendlandQuintic),
Tait's equation with gamma = 7, rho0 = 1000, c0 = 10 sqrt(2 g 2 m), Monaghan's artificial
viscosity alpha = 0.1 (beta = 0), g = 9.81. The time step is the example's initial one,
dt = 0.125 h / c0, held fixed in both codes (the example adapts it: here
--no-adaptive-timestep). The example runs to 2.5 s (30 min); both codes stop at
T = t sqrt(2 g / a) = 3.4 (t = 0.77 s), past the last point of Martin & Moyce's table,
and the figure of merit is wall time per simulated second. The front is the largest x
of the fluid, Z = x_max / a, as the example's own post-processing measures it.
"""
import argparse
import math
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
from common import lp, header, load, wall, ratio, fmt, save, ROOT  # noqa: E402

sys.path.insert(0, os.path.join(ROOT, "tools"))
from dam_break_plot import MARTIN_MOYCE  # noqa: E402  (VALIDATION.md's table)

G = 9.81
RHO0 = 1000.0
A = 1.0            # column width (Martin & Moyce's a)
H_COL = 2.0        # column height
TANK = 4.0         # tank length and height
LAYERS = 4         # wall layers of the example (non-staggered)
GAMMA = 7.0
ALPHA = 0.1
HDX = 1.3
C0 = 10.0 * math.sqrt(2 * G * H_COL)
TS = math.sqrt(2 * G / A)   # T = t * TS

MATCHED = [
    "geometry: 1 x 2 m column, 4 x 4 m tank, 4 wall layers, the example's particle positions "
    "(checked equal to pysph.tools.geometry's when PySPH is installed), m = dx^2 rho0",
    "h = 1.3 dx, fixed in libparticle; kernel Wendland C2 (PySPH: WendlandQuintic, the same "
    "function, support 2h)",
    "Tait EOS, gamma = 7, rho0 = 1000, c0 = 10 sqrt(2 g H) = 62.6 m/s, B = rho0 c0^2 / gamma",
    "Monaghan artificial viscosity alpha = 0.1, beta = 0, no physical viscosity",
    "g = 9.81 on the fluid only, fixed dt = 0.125 h / c0 from the first step (PySPH "
    "--no-adaptive-timestep --n-damp 0), same end time, single thread (PySPH --no-openmp), "
    "front = max x of the fluid",
]
UNMATCHED = [
    "density: PySPH's WCSPH integrates the continuity equation; libparticle sums it "
    "(rho = sum m W), which near the free surface reads low and is why libparticle cuts "
    "negative pressure to 0; with m = dx^2 rho0 on the block's 1/33 m spacing its summed "
    "interior density starts 2% below rho0",
    "integrator: PySPH's PECIntegrator (predictor-corrector, 2 force evaluations per step); "
    "libparticle's symplectic Euler (1 per step)",
    "walls: PySPH's boundary particles get their density from the continuity equation and "
    "the Hughes-Graham pressure correction; libparticle extrapolates the wall pressure "
    "(Adami, Hu & Adams 2012) and adds a box collider at the wall face (x = y = dx/2, "
    "x = 4 - dx/2) as a hard guarantee",
    "h: the example updates h from the density (update_h=True); libparticle's h is fixed",
    "artificial viscosity: PySPH uses the local mean sound speed of the pair, libparticle c0",
    "the time step is held at the example's initial value (the example adapts it, and ramps "
    "it up over its first 50 steps)",
]


def mgrid_axis(start, stop, step):
    """What numpy's mgrid gives for a real step: start + k step, k < ceil((stop-start)/step)."""
    k = int(math.ceil((stop - start) / step))
    return np.arange(0, k) * step + start


def layout(dx):
    """The example's particle positions, computed here without PySPH (same formulas):
    (fluid x, fluid y, wall x, wall y)."""
    n1, n2 = int(A / dx) + 1, int(H_COL / dx) + 1
    fx, fy = np.meshgrid(np.linspace(-A / 2, A / 2, n1), np.linspace(-H_COL / 2, H_COL / 2, n2),
                         indexing="ij")
    fx, fy = fx.ravel() + A / 2 + dx, fy.ravel() + H_COL / 2 + dx
    start, end = (1 - LAYERS) * dx, LAYERS * dx
    tx, ty = np.meshgrid(mgrid_axis(start, TANK + end, dx), mgrid_axis(start, TANK + end, dx),
                         indexing="ij")
    inside = (tx > 0) & (tx < TANK) & (ty > 0) & (ty < TANK + 10 * TANK)
    return fx, fy, tx[~inside] + 2.0 - TANK / 2, ty[~inside] + 0.0


def settings(dx, t_end):
    h = HDX * dx
    dt = 0.125 * h / C0
    return {"dx": dx, "h": h, "dt": dt, "t_end": t_end, "steps": int(math.ceil(t_end / dt)),
            "c0": C0, "mass": dx * dx * RHO0}


# ---- libparticle -----------------------------------------------------------------------
def run_libparticle(dx, t_end, sample_T=0.02):
    s = settings(dx, t_end)
    fx, fy, tx, ty = layout(dx)
    nf, nw = len(fx), len(tx)
    w = lp.World(integrator="symplectic_euler", capacity=nf + nw, guard=False)
    water = w.spawn(np.c_[fx, fy, np.zeros(nf)], mass=s["mass"], groups=1)
    walls = w.spawn(np.c_[tx, ty, np.zeros(nw)], mass=s["mass"], groups=2)
    w.pin(walls)
    w.add(lp.Fluid(RHO0, s["h"], C0, ALPHA, gamma=GAMMA, dim=2, kernel="wendland",
                   gravity=(0, -G, 0), boundary_group=2))
    w.add(lp.Gravity((0, -G, 0), group=1))
    w.add(lp.Box((dx / 2, dx / 2, -1), (TANK - dx / 2, 100 * TANK, 1), restitution=0.0,
                 group=1))
    rows = w.rows(water)
    every = max(1, int(round(sample_T / TS / s["dt"])))
    T, Z = [0.0], [float(w.pos[rows, 0].max()) / A]
    done = 0
    t0 = wall()
    while done < s["steps"]:
        k = min(every, s["steps"] - done)
        w.run(k, s["dt"])
        done += k
        T.append(w.time * TS)
        Z.append(float(w.pos[rows, 0].max()) / A)
    secs = wall() - t0
    dt_limit = w.systems[0].max_stable_dt(w)
    return {"code": "libparticle", "n_fluid": nf, "n_wall": nw, "steps": done,
            "evals_per_step": 1, "dt": s["dt"], "t_end": w.time, "seconds": secs,
            "loop_seconds": secs, "T": T, "Z": Z, "dt_limit_end": dt_limit,
            "finite": bool(np.isfinite(np.asarray(w.pos)).all())}


# ---- PySPH -----------------------------------------------------------------------------
def run_pysph(dx, t_end, sample_T=0.02):
    from pysph.examples import dam_break_2d as ex
    from pysph.tools.geometry import get_2d_block, get_2d_tank
    s = settings(dx, t_end)
    # the layout this script gives libparticle is the example's, point for point
    fx, fy, tx, ty = layout(dx)
    bx, by = get_2d_block(dx=dx, length=A, height=H_COL, center=[0.5, 1])
    wx, wy = get_2d_tank(dx=dx, length=TANK, height=TANK, base_center=[2, 0],
                         num_layers=LAYERS)
    same = (np.allclose(bx + dx, fx, atol=1e-12) and np.allclose(by + dx, fy, atol=1e-12)
            and np.allclose(wx, tx, atol=1e-12) and np.allclose(wy, ty, atol=1e-12))
    if not same:
        raise SystemExit("layout differs from pysph.tools.geometry's")
    every = max(1, int(round(sample_T / TS / s["dt"])))
    rec = {"T": [], "Z": [], "t_first": None, "steps": 0, "dt": None, "n": None}

    class Timed(ex.DamBreak2D):
        def post_step(self, solver):
            rec["steps"] += 1
            if rec["t_first"] is None:   # the first step ends: compilation and setup are over
                rec["t_first"] = wall()
                rec["steps_first"] = solver.count
                rec["t_sim_first"] = solver.t
            if rec["steps"] % every == 0:
                x = self.particles[0].get("x")
                rec["T"].append(solver.t * TS)
                rec["Z"].append(float(x.max()) / A)
            rec["dt"] = solver.dt
            rec["t_last"] = solver.t

    out = tempfile.mkdtemp(prefix="pysph-dam-")
    app = Timed(fname="dam_break_2d", output_dir=out)
    t0 = wall()
    app.run(["--tf", repr(t_end), "--timestep", repr(s["dt"]), "--no-adaptive-timestep",
             "--n-damp", "0", "--no-openmp", "--pfreq", "100000000", "-q", "-d", out])
    t1 = wall()
    nf = app.particles[0].get_number_of_particles()
    nw = app.particles[1].get_number_of_particles()
    steps_loop = rec["steps"] - 1
    loop = t1 - rec["t_first"]
    return {"code": "PySPH", "n_fluid": nf, "n_wall": nw, "steps": rec["steps"],
            "evals_per_step": 2, "dt": rec["dt"], "t_end": rec["t_last"], "seconds": t1 - t0,
            "loop_seconds": loop, "loop_steps": steps_loop,
            "loop_sim_seconds": rec["t_last"] - rec["t_sim_first"],
            "T": [0.0] + rec["T"], "Z": [float(fx.max()) / A] + rec["Z"],
            "finite": True}


def front_errors(T, Z):
    """Relative difference of the front from Martin & Moyce's points with 0.8 <= T <= 3.3."""
    errs = []
    for Te, Ze in MARTIN_MOYCE:
        if 0.8 <= Te <= 3.3 and T[-1] >= Te:
            errs.append((float(np.interp(Te, T, Z)) - Ze) / Ze)
    return errs


def plot(results, path):
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=110)
    for r, style in zip(results, ("-", "--")):
        ax.plot(r["T"], r["Z"], style, lw=1.8, label="%s (%d fluid particles)"
                % (r["code"], r["n_fluid"]))
    te, ze = zip(*MARTIN_MOYCE)
    ax.plot(te, ze, "s", ms=5, mfc="none", color="k", label="Martin & Moyce (1952)")
    ax.set_xlabel("T = t sqrt(2g/a)")
    ax.set_ylabel("Z = front x / a")
    ax.set_title("2D dam break, PySPH dam_break_2d setup, dx = 0.03 m")
    ax.set_xlim(0, 3.5)
    ax.set_ylim(0.8, 4.5)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="libparticle only, dx = 0.1, to T = 0.5 (a self-check)")
    ap.add_argument("--lib-only", action="store_true", help="libparticle only, full size")
    ap.add_argument("--dx", type=float, default=0.03)
    ap.add_argument("--T-end", type=float, default=3.4, help="end, in T = t sqrt(2g/a)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--plot", default=None, help="PNG of both fronts against Martin & Moyce")
    a = ap.parse_args(argv)
    dx, T_end = (0.1, 0.5) if a.quick else (a.dx, a.T_end)
    t_end = T_end / TS
    s = settings(dx, t_end)
    header("SPH dam break: PySPH dam_break_2d (WCSPH) vs libparticle lp.Fluid; dx = %g, "
           "h = %.4g, dt = %.4g s, %d steps to t = %.3f s" % (dx, s["h"], s["dt"], s["steps"],
                                                           t_end), MATCHED, UNMATCHED)
    load0 = load()
    results = [run_libparticle(dx, t_end)]
    if not (a.quick or a.lib_only):
        results.append(run_pysph(dx, t_end))
    lib_rate = results[0]["loop_seconds"] / results[0]["t_end"]
    print("\n| code | fluid + wall particles | steps | force evals/step | time s | "
          "s per simulated s | particle-steps/s | peer / libparticle (time per sim. s) | "
          "front vs Martin & Moyce, 0.8<=T<=3.3 |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|")
    for r in results:
        n = r["n_fluid"] + r["n_wall"]
        steps = r.get("loop_steps", r["steps"])
        per_sim = r["loop_seconds"] / r.get("loop_sim_seconds", r["t_end"])
        r["per_sim_second"] = per_sim
        r["psps"] = n * steps / r["loop_seconds"]
        r["ratio"] = ratio(per_sim, lib_rate)
        e = front_errors(r["T"], r["Z"])
        r["front_err"] = [min(e), max(e)] if e else None
        print("| %s | %d + %d | %d | %d | %.1f | %.1f | %.3g | %s | %s |" % (
            r["code"], r["n_fluid"], r["n_wall"], r["steps"], r["evals_per_step"],
            r["seconds"], per_sim, r["psps"], fmt(r["ratio"], "%.2f"),
            "%+.0f%% to %+.0f%%" % (100 * min(e), 100 * max(e)) if e else "n/a"))
    if len(results) > 1:
        p = results[1]
        print("(PySPH: time s includes its code generation and Cython compilation (%.1f s "
              "before the first step ended); per simulated second and particle-steps/s "
              "count the steps after the first)" % (p["seconds"] - p["loop_seconds"]))
    print("load average at end:", load())
    if a.plot:
        plot(results, a.plot)
        print("plot:", a.plot)
    save(a.json, {"problem": "sph", "rows": results, "load_start": load0,
                  "settings": s, "matched": MATCHED, "unmatched": UNMATCHED})
    lib = results[0]
    ok = lib["finite"] and lib["Z"][-1] > lib["Z"][0]
    if not ok:
        print("FAILED: libparticle's dam break did not advance")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
