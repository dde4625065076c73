#!/usr/bin/env python3
"""Granular: pymunk (Chipmunk2D) pouring N circles into a box, against libparticle's
particle contacts in 2D at the same N, radius, restitution, friction and dt (issue 23,
item 3).

    python tools/bench/peers/granular.py            # pymunk at N = 1e3, 1e4; libparticle when it can
    python tools/bench/peers/granular.py --quick    # the scene and the libparticle side, no pymunk
    python tools/bench/peers/granular.py --json out.json

libparticle's side is soft-sphere DEM (lp.Contacts, issue 18; docs/contacts.md): a
linear spring-dashpot with the stiffness chosen for impacts up to 1 m/s (overlap about
1% of r), so each 1 ms step runs as many sub-steps as its stable dt needs.

The scene: N circles of radius r = 1 cm, mass 1 g, released from rest on a jittered
lattice (pitch 2.5 r, ceil(sqrt N) columns) into an open box whose floor and walls are
fixed segments just outside the lattice; g = 9.81 m/s^2 down; restitution e = 0.5 and
friction mu = 0.5 for every pair (pymunk multiplies the two shapes' values, so each
shape gets sqrt(e) and sqrt(mu)); dt = 1 ms, 500 steps (0.5 s: the lattice falls and
collapses into a pile). Time per step is the mean over the run.
"""
import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import lp, header, load, wall, ratio, fmt, save  # noqa: E402

R, MASS, E, MU, G, DT, STEPS = 0.01, 1e-3, 0.5, 0.5, 9.81, 1e-3, 500

MATCHED = [
    "N, radius 1 cm, mass 1 g, restitution 0.5 and friction 0.5 per pair, g, dt = 1 ms, "
    "500 steps, the same jittered initial lattice and the same box",
    "2D, one thread",
]
UNMATCHED = [
    "pymunk runs rigid bodies (rotation, rolling friction through torque) with an "
    "iterative impulse solver (10 iterations, pymunk's default), collision slop set to "
    "r/10 (its default, 0.1, is meant for pixel units); its broad phase is its default "
    "bounding-box tree",
    "libparticle runs soft spheres (no rotation, viscous-capped Coulomb friction, no "
    "tangential spring), each 1 ms step in sub-steps of at most max_stable_dt (the "
    "contact stiffness is chosen for 1 m/s impacts); its box collider treats particles "
    "as points, so its faces are set one radius inside pymunk's",
]


def scene(n, seed=11):
    """(positions (n, 2), box (x0, x1, y0)) of the released lattice."""
    cols = int(math.ceil(math.sqrt(n)))
    pitch = 2.5 * R
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    x = (k % cols + 0.5) * pitch + rng.uniform(-0.2, 0.2, n) * R
    y = (k // cols + 0.5) * pitch + R + rng.uniform(-0.2, 0.2, n) * R
    return np.c_[x, y], (0.0, cols * pitch, 0.0)


def run_pymunk(n, steps=STEPS):
    import pymunk
    pos, (x0, x1, y0) = scene(n)
    space = pymunk.Space()
    space.gravity = (0.0, -G)
    space.collision_slop = R / 10
    top = pos[:, 1].max() + 10 * R
    walls = [pymunk.Segment(space.static_body, (x0, y0), (x1, y0), 0.0),
             pymunk.Segment(space.static_body, (x0, y0), (x0, top), 0.0),
             pymunk.Segment(space.static_body, (x1, y0), (x1, top), 0.0)]
    for s in walls:
        s.elasticity, s.friction = math.sqrt(E), math.sqrt(MU)
    space.add(*walls)
    moment = pymunk.moment_for_circle(MASS, 0, R)
    bodies = []
    for p in pos:
        b = pymunk.Body(MASS, moment)
        b.position = (float(p[0]), float(p[1]))
        c = pymunk.Circle(b, R)
        c.elasticity, c.friction = math.sqrt(E), math.sqrt(MU)
        space.add(b, c)
        bodies.append(b)
    t0 = wall()
    for _ in range(steps):
        space.step(DT)
    secs = wall() - t0
    xy = np.array([tuple(b.position) for b in bodies])
    return {"code": "pymunk %s" % pymunk.version, "n": n, "steps": steps, "seconds": secs,
            "per_step": secs / steps, "inside": float(np.mean((xy[:, 0] > x0 - R)
                                                             & (xy[:, 0] < x1 + R)
                                                             & (xy[:, 1] > y0 - R))),
            "mean_height_drop": float(np.mean(pos[:, 1]) - np.mean(xy[:, 1]))}


def libparticle_side(n, steps=STEPS):
    """The same scene on libparticle (lp.Contacts, issue 18); None if lp has no Contacts."""
    Contacts = getattr(lp, "Contacts", None)
    if Contacts is None:
        return None
    pos, (x0, x1, y0) = scene(n)
    w = lp.World(integrator="symplectic_euler", capacity=n, guard=False)
    w.spawn(np.c_[pos, np.zeros(n)], mass=MASS, radius=R)
    w.add(lp.Gravity((0, -G, 0)))
    w.add(lp.Box((x0 + R, y0 + R, -1), (x1 - R, 1e3, 1), restitution=E, friction=MU))
    c = w.add(Contacts(restitution=E, friction=MU, speed=1.0))
    w.substeps = int(math.ceil(DT / c.max_stable_dt()))
    t0 = wall()
    w.run(steps, DT)
    secs = wall() - t0
    xy = np.array(w.pos[:, :2])
    return {"code": "libparticle", "n": n, "steps": steps, "seconds": secs,
            "per_step": secs / steps, "inside": float(np.mean((xy[:, 0] > x0 - R)
                                                             & (xy[:, 0] < x1 + R)
                                                             & (xy[:, 1] > y0 - R))),
            "mean_height_drop": float(np.mean(pos[:, 1]) - np.mean(xy[:, 1]))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="no pymunk: the scene and the "
                    "libparticle side at N = 100, 20 steps")
    ap.add_argument("--sizes", default="1000,10000")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    header("Granular: N circles poured into a box, pymunk vs libparticle contacts", MATCHED,
           UNMATCHED)
    load0 = load()
    sizes = [100] if a.quick else [int(s) for s in a.sizes.split(",")]
    steps = 20 if a.quick else STEPS
    rows = []
    bad = []
    for n in sizes:
        pos, (x0, x1, y0) = scene(n)
        if not (pos[:, 0].min() - R > x0 and pos[:, 0].max() + R < x1 and pos[:, 1].min() - R > y0):
            bad.append("N = %d: the lattice does not fit the box" % n)
        mine = libparticle_side(n, steps)
        peer = None if a.quick else run_pymunk(n, steps)
        for r in (peer, mine):
            if r is not None:
                r["ratio"] = ratio(r["seconds"], mine["seconds"]) if mine else None
                rows.append(r)
        if mine is None:
            rows.append({"code": "libparticle", "n": n, "steps": steps, "seconds": None,
                         "per_step": None, "ratio": None, "inside": None,
                         "note": "not done: lp.Contacts does not exist yet (issue 18)"})
    print("\n| code | N | ms per step | peer / libparticle | inside the box at the end | "
          "mean drop of the centres (m) |")
    print("|---|---:|---:|---:|---:|---:|")
    for r in rows:
        if r["seconds"] is None:
            print("| %s | %d | %s | | | |" % (r["code"], r["n"], r["note"]))
        else:
            print("| %s | %d | %.3f | %s | %.3f | %.3f |" % (
                r["code"], r["n"], 1e3 * r["per_step"], fmt(r["ratio"], "%.2f"), r["inside"],
                r["mean_height_drop"]))
    print("load average at end:", load())
    save(a.json, {"problem": "granular", "rows": rows, "load_start": load0,
                  "matched": MATCHED, "unmatched": UNMATCHED})
    if bad:
        print("FAILED:", bad)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
