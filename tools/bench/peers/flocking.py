#!/usr/bin/env python3
"""Flocking: the ABM framework comparison's Flocking model (JuliaDynamics
ABMFrameworksComparison, Flocking/DECLARATION.md) in Mesa and in libparticle, and 10^5
boids in libparticle alone (issue 23, item 2).

    python tools/bench/peers/flocking.py              # small and large, Mesa and libparticle; 1e5
    python tools/bench/peers/flocking.py --quick      # libparticle only, small, 10 steps + checks
    python tools/bench/peers/flocking.py --json out.json

The declaration: 2D periodic space; each step every bird, in a fresh random order,
finds its neighbours within `vision` (itself excluded, N of them), and sets
    vel <- normalize(vel + (0.03 sum(x_j - x) - 0.015 sum_{|x_j - x| < 1} (x_j - x)
                            + 0.05 sum v_j) / max(N, 1))
then moves by speed 1 along vel. Small: 100 x 100, 200 birds, vision 5; large:
150 x 150, 400 birds, vision 15; 100 steps; a run is building the model and stepping
it (the comparison's timing), the median over alternated runs counts.

libparticle has no periodic bounds and no per-agent rules: how it is emulated is in
EMULATION below, with what it costs.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import lp, header, load, wall, ratio, fmt, save  # noqa: E402

COHERE, SEPARATE, MATCH, SEPARATION, SPEED, STEPS = 0.03, 0.015, 0.05, 1.0, 1.0, 100
CASES = {"small": (100.0, 200, 5.0), "large": (150.0, 400, 15.0)}

MATCHED = [
    "space extent, bird count, vision, speed 1, separation 1, cohere 0.03, separate 0.015, "
    "match 0.05, 100 steps, float64 positions and velocities, unit headings",
    "periodic space: positions wrap, and neighbours are found across the edges (exact: "
    "ghost images, see EMULATION)",
    "a timed run builds the model (random positions and headings) and runs 100 steps",
]
UNMATCHED = [
    "activation: the declaration (and Mesa) update the birds one by one in a random order, "
    "each seeing the already-moved ones; libparticle updates all birds at once from the "
    "step's start state (a force system, synchronous)",
    "separation: the declaration divides the separation sum by N (all neighbours within "
    "vision); libparticle's second Flock (radius 1, k_coherence = -0.015) divides it by the "
    "count within 1",
    "movement: libparticle's explicit Euler moves each bird along the heading of the "
    "previous step (x += v dt, then v is updated and normalised), the declaration along "
    "the new one: the same walk of unit steps, one step behind in heading",
]
EMULATION = [
    "the rule: World(integrator='euler') with mass 1 and dt = 1 gives v <- v + F; "
    "lp.Flock(k_coherence=0.03, k_alignment=0.05, alignment='seed', radius=vision, "
    "min_speed=1, max_speed=1, dim=2) gives F = 0.03 (O - x) + 0.05 V (O, V: the means over "
    "the N neighbours) and the normalisation after the step; a second lp.Flock(radius=1, "
    "k_coherence=-0.015, k_alignment=0) the separation",
    "periodic bounds, between steps from Python: positions are wrapped into [0, L) and "
    "every bird within `vision` of an edge gets ghost copies shifted by +-L (corners "
    "too), spawned as extra particles with the bird's velocity (they are seen as "
    "neighbours, and despawned before the next step; the birds keep rows 0..n-1). "
    "Neighbour sets are then exactly the periodic ones (vision < L/2); checked against a "
    "minimum-image brute force by --quick",
]


def init_state(rng, n, L):
    x = rng.random((n, 2)) * L
    d = rng.uniform(-1, 1, size=(n, 2))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return x, d


# ---- Mesa ---------------------------------------------------------------------------------
def mesa_model_class():
    from mesa import Model
    from mesa.experimental.continuous_space import ContinuousSpace, ContinuousSpaceAgent

    class Bird(ContinuousSpaceAgent):
        def __init__(self, model, space, position, heading, vision):
            super().__init__(space, model)
            self.position = position
            self.heading = heading
            self.vision = vision

        def step(self):
            near, dist = self.get_neighbors_in_radius(radius=self.vision)
            n = len(near)
            if n:
                rel = self.space.calculate_difference_vector(self.position, agents=near)
                steer = COHERE * rel.sum(axis=0) - SEPARATE * rel[dist < SEPARATION].sum(axis=0)
                steer = steer + MATCH * np.sum([b.heading for b in near], axis=0)
                h = self.heading + steer / n
                self.heading = h / np.linalg.norm(h)
            self.position = self.position + SPEED * self.heading

    class Flock(Model):
        def __init__(self, seed, n, L, vision):
            super().__init__(seed=seed)
            self.space = ContinuousSpace([[0, L], [0, L]], torus=True, random=self.random,
                                         n_agents=n)
            x, d = init_state(self.rng, n, L)
            for i in range(n):
                Bird(self, self.space, x[i], d[i], vision)

        def step(self):
            self.agents.shuffle_do("step")

    return Flock


def run_mesa(case, seed, steps=STEPS):
    L, n, vision = CASES[case]
    model = mesa_model_class()(seed, n, L, vision)
    for _ in range(steps):
        model.step()
    return model


# ---- libparticle --------------------------------------------------------------------------
class LPFlock:
    """The declaration's model on libparticle (EMULATION)."""

    def __init__(self, seed, n, L, vision, periodic=True):
        rng = np.random.default_rng(seed)
        x, d = init_state(rng, n, L)
        self.n, self.L, self.r, self.periodic = n, L, vision, periodic
        self.w = lp.World(integrator="euler", capacity=2 * n + 64, guard=False, seed=seed)
        self.ids = self.w.spawn(np.c_[x, np.zeros(n)], vel=np.c_[d, np.zeros(n)], mass=1.0)
        self.w.add(lp.Flock(k_coherence=COHERE, k_alignment=MATCH, alignment="seed",
                            radius=vision, min_speed=SPEED, max_speed=SPEED, dim=2))
        self.w.add(lp.Flock(k_coherence=-SEPARATE, k_alignment=0.0, radius=SEPARATION, dim=2))
        self.ghosts = None
        self.emul_seconds = 0.0
        self.step_seconds = 0.0

    def images(self, x, v):
        """Ghost copies (positions, velocities) of the birds within r of an edge."""
        L, r = self.L, self.r
        sx = np.where(x[:, 0] < r, L, np.where(x[:, 0] >= L - r, -L, 0.0))
        sy = np.where(x[:, 1] < r, L, np.where(x[:, 1] >= L - r, -L, 0.0))
        parts = []
        for ax, ay in ((1, 0), (0, 1), (1, 1)):
            m = ((sx != 0) | (ax == 0)) & ((sy != 0) | (ay == 0))
            if m.any():
                p = x[m].copy()
                p[:, 0] += ax * sx[m]
                p[:, 1] += ay * sy[m]
                parts.append((p, v[m]))
        if not parts:
            return np.zeros((0, 3)), np.zeros((0, 3))
        return np.concatenate([p for p, _ in parts]), np.concatenate([q for _, q in parts])

    def prepare(self):
        """Wraps the birds into [0, L) and puts the ghosts in place."""
        w, n = self.w, self.n
        if self.ghosts is not None and len(self.ghosts):
            w.despawn(self.ghosts)
        self.ghosts = None
        if not self.periodic:
            return
        x = np.mod(np.array(w.pos[:n]), self.L)
        w.pos[:n] = x
        gp, gv = self.images(x, np.array(w.vel[:n]))
        self.ghosts = w.spawn(gp, vel=gv, mass=1.0) if len(gp) else None

    def step(self):
        t0 = wall()
        self.prepare()
        t1 = wall()
        self.w.step(1.0)
        t2 = wall()
        self.emul_seconds += t1 - t0
        self.step_seconds += t2 - t1

    def run(self, steps=STEPS):
        for _ in range(steps):
            self.step()
        self.prepare()  # final wrap, ghosts removed
        return self

    def bird_pos(self):
        return np.array(self.w.pos[:self.n, :2])


def run_lp(case, seed, steps=STEPS, periodic=True):
    L, n, vision = CASES[case] if isinstance(case, str) else case
    return LPFlock(seed, n, L, vision, periodic).run(steps)


def periodic_counts(x, L, r):
    """Neighbours within r of each bird (itself excluded), minimum image: brute force."""
    d = x[:, None, :] - x[None, :, :]
    d -= L * np.round(d / L)
    d2 = (d ** 2).sum(axis=2)
    return (d2 <= r * r).sum(axis=1) - 1


def check_emulation(seed=3):
    """The ghost emulation gives every bird exactly its periodic neighbour count, the birds
    keep their rows, and the walk is one unit per step. Returns a list of failures."""
    bad = []
    rt = 1e-12 if lp.PRECISION == "double" else 1e-5   # a float build's state is single
    L, n, r = CASES["small"]
    f = LPFlock(seed, n, L, r)
    for k in range(12):
        f.prepare()
        x = f.bird_pos()
        if not (np.asarray(f.w.rows(f.ids)) == np.arange(n)).all():
            bad.append("birds moved rows at step %d" % k)
        got = np.array([len(a) - 1 for a in f.w.neighbors(np.c_[x, np.zeros(n)], radius=r)])
        want = periodic_counts(x, L, r)
        if not (got == want).all():
            bad.append("step %d: %d birds with a wrong periodic neighbour count"
                       % (k, int((got != want).sum())))
        before = x.copy()
        f.w.step(1.0)
        moved = np.array(f.w.pos[:n, :2]) - before
        if not np.allclose(np.hypot(moved[:, 0], moved[:, 1]), SPEED, rtol=rt, atol=0):
            bad.append("step %d: a bird did not move by exactly 1" % k)
        sp = np.hypot(*np.array(f.w.vel[:n, :2]).T)
        if not np.allclose(sp, SPEED, rtol=rt, atol=0):
            bad.append("step %d: a heading is not a unit vector" % k)
    return bad


def polar_order(v):
    return float(np.linalg.norm(v.sum(axis=0)) / len(v))


def big_run(n=10 ** 5, steps=STEPS, seed=5):
    """10^5 boids at the large case's density and vision, periodic (ghosts)."""
    L0, n0, r = CASES["large"]
    L = L0 * (n / n0) ** 0.5
    t0 = wall()
    f = LPFlock(seed, n, L, r)
    build = wall() - t0
    pairs = []

    def count():
        x = f.bird_pos()
        nb = f.w.neighbors(np.c_[x, np.zeros(n)], radius=r)   # the ghosts are in place
        return sum(len(a) for a in nb) - n

    f.prepare()
    pairs.append(count())
    for k in range(steps):
        f.step()
        if k in (steps // 2 - 1, steps - 1):
            f.prepare()
            pairs.append(count())
    f.prepare()
    secs = f.emul_seconds + f.step_seconds
    mean_pairs = float(np.mean(pairs))
    return {"n": n, "L": L, "vision": r, "steps": steps, "build_seconds": build,
            "seconds": secs, "step_seconds": f.step_seconds, "emul_seconds": f.emul_seconds,
            "pairs_per_step": mean_pairs, "pairs_per_s": mean_pairs * steps / f.step_seconds,
            "pairs_per_s_with_emulation": mean_pairs * steps / secs}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="libparticle only: checks + a short run")
    ap.add_argument("--runs", type=int, default=3, help="alternated runs per code and case")
    ap.add_argument("--big", type=int, default=10 ** 5, help="boids of the libparticle-only run")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    header("Flocking (ABMFrameworksComparison declaration): Mesa vs libparticle", MATCHED,
           UNMATCHED)
    print("emulation in libparticle:")
    for e in EMULATION:
        print("  -", e)
    load0 = load()
    bad = check_emulation()
    print("\nemulation check (periodic neighbour counts = minimum-image brute force, unit "
          "steps, unit headings, rows kept):", "ok" if not bad else "FAILED: %s" % bad)
    if a.quick:
        f = run_lp("small", 1, steps=10)
        print("quick run: 10 steps of the small case, polar order %.3f" % polar_order(
            np.array(f.w.vel[:f.n, :2])))
        return 1 if bad else 0
    rows = []
    for case in ("small", "large"):
        t = {"Mesa": [], "libparticle": [], "libparticle, no periodic emulation": []}
        emul = []
        order = {"Mesa": [], "libparticle": []}
        for k in range(a.runs):
            seed = 100 + k
            t0 = wall()
            m = run_mesa(case, seed)
            t["Mesa"].append(wall() - t0)
            order["Mesa"].append(polar_order(np.array([b.heading for b in m.agents])))
            t0 = wall()
            f = run_lp(case, seed)
            t["libparticle"].append(wall() - t0)
            emul.append(f.emul_seconds)
            order["libparticle"].append(polar_order(np.array(f.w.vel[:f.n, :2])))
            t0 = wall()
            run_lp(case, seed, periodic=False)
            t["libparticle, no periodic emulation"].append(wall() - t0)
        med = {k: float(np.median(v)) for k, v in t.items()}
        for code, ts in t.items():
            rows.append({"case": case, "code": code, "median_s": med[code],
                         "min_s": float(min(ts)), "ratio": ratio(med[code], med["libparticle"]),
                         "emul_s": float(np.median(emul)) if code == "libparticle" else None,
                         "polar_order": float(np.median(order[code])) if code in order else None})
    print("\n| case | code | median s per run (build + 100 steps) | best | peer / libparticle | "
          "of which periodic emulation | polar order after 100 steps (median) |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print("| %s | %s | %.4f | %.4f | %s | %s | %s |" % (
            r["case"], r["code"], r["median_s"], r["min_s"], fmt(r["ratio"], "%.2f"),
            fmt(r["emul_s"], "%.4f s"), fmt(r["polar_order"], "%.2f")))
    big = big_run(a.big)
    print("\nlibparticle alone, %d boids, L = %.0f, vision %g, periodic (ghosts), %d steps: "
          "%.2f s (%.2f s in w.step, %.2f s wrapping and ghosts), %.3g neighbour pairs per "
          "step, %.3g pairs/s in w.step (%.3g with the emulation)" % (
              big["n"], big["L"], big["vision"], big["steps"], big["seconds"],
              big["step_seconds"], big["emul_seconds"], big["pairs_per_step"],
              big["pairs_per_s"], big["pairs_per_s_with_emulation"]))
    print("load average at end:", load())
    save(a.json, {"problem": "flocking", "rows": rows, "big": big, "load_start": load0,
                  "matched": MATCHED, "unmatched": UNMATCHED, "emulation": EMULATION,
                  "check": bad})
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
