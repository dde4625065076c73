"""Colliders with the step's fast paths, from Python (issue 7, item 6).

The C tests (tests/c/test_collide_speed.c) hold the fast paths to the physics and to
the bits; these check the same contract through the binding. References:
- static Coulomb friction (../shared/VALIDATION.md): on an incline with tan(alpha) <= mu
  a particle at rest stays at rest. Gravity, drag and wind stay folded into the
  integrator's coefficients with colliders present, so the step's acceleration of a
  held particle is zero only up to the rounding of k m against 1 (k = 1/m rounded: in
  double 1.8e-15 m/s^2 for m = 2.5 and m = 3, in float 9.5e-7 for m = 3.7); it must
  still be exactly where it was (compared with ==, at the origin, where a drift of
  h^2 * 1e-15 ~ 1e-19 m is many ulps);
- nothing touches, nothing changes: particles that never come within the touching
  distance of a surface move bit for bit as in the same world without colliders (the
  contact force adds nothing, and the chunks without contacts take the integrator's
  folded-only pass, the same arithmetic), whatever their chunk-mates do."""
import math

import numpy as np
import pytest

import libparticle as lp


@pytest.mark.parametrize("integrator", ["verlet", "rk4", "symplectic_euler", "euler"])
@pytest.mark.parametrize("mass", [1.0, 2.5, 3.0, 3.7])
def test_held_at_rest_exactly_with_folded_forces(integrator, mass):
    a = math.atan(0.5)  # tan(alpha) = 0.5 < mu = 0.6
    w = lp.World(integrator=integrator)
    w.add(lp.Gravity())
    w.add(lp.Drag(kd=0.3))
    w.add(lp.Wind(velocity=(0.5, 0, 0.2), k=0.2))  # 0.1 N: inside the friction cone
    w.add(lp.Plane(normal=(-math.sin(a), math.cos(a), 0), friction=0.6, group=1))
    w.add(lp.Plane(friction=0.6, group=2))
    w.spawn([[0, 0, 0], [0, 0, 0]], mass=mass, groups=[1, 2])
    for _ in range(20):
        w.run(100, 1 / 60)
        assert (w.pos == 0).all() and (w.vel == 0).all(), (w.pos, w.vel)


def test_untouched_particles_bit_for_bit_free():
    rng = np.random.default_rng(11)
    n = 700
    pos = np.column_stack([rng.uniform(-10, 10, n), rng.uniform(5, 15, n), rng.uniform(-10, 10, n)])
    vel = rng.uniform(-1, 1, (n, 3))
    mass = rng.uniform(0.5, 3, n)
    worlds = []
    for colliders in (False, True):
        w = lp.World(integrator="verlet")
        w.add(lp.Gravity())
        w.add(lp.Drag(kd=0.05))
        w.add(lp.Wind(velocity=(1, 0, -0.5), k=0.02))
        if colliders:
            w.add(lp.Box(lo=(-50, -50, -50), hi=(50, 50, 50), group=1))
            floor = w.add(lp.Plane(point=(0, -20, 0), restitution=0.5, friction=0.3, group=2))
        w.spawn(pos, vel=vel, mass=mass)
        if colliders:
            # chunk-mates that bounce and slide on a floor of their own
            k = n // 2
            q = np.column_stack([rng.uniform(-10, 10, k), rng.uniform(-20, -19.5, k),
                                 rng.uniform(-10, 10, k)])
            w.spawn(q, vel=rng.uniform(-2, 2, (k, 3)), mass=rng.uniform(0.5, 3, k), groups=2)
        worlds.append(w)
    free, boxed = worlds
    hits = 0
    for _ in range(60):
        free.step(1 / 60)
        boxed.step(1 / 60)
        hits += floor.impacts + floor.touching
    assert hits > 100  # the chunk-mates did collide
    assert free.pos.tobytes() == boxed.pos[:n].tobytes()
    assert free.vel.tobytes() == boxed.vel[:n].tobytes()
