"""A force written in Python (lp.PythonForce): a harmonic trap F = -k m x.

Reference: x(t) = x0 cos(w t) with w = sqrt(k). RK4's phase error on the harmonic
oscillator is w t (w dt)^4 / 120 (its amplification factor against exp(i w dt)): with
w = 2 pi and dt = 1/200 s, after 1.25 s (x crosses zero there, where a phase error
shows in full) that is 6.4e-8 |x0|; the check allows 1e-6 (1e-4 in float, whose
rounding dominates). Also shows a callback reading the state every 50 steps.
Run: python examples/python/custom_force.py"""
import math
import sys
from typing import Any

import numpy as np
import numpy.typing as npt

import libparticle as lp

K = (2 * math.pi) ** 2  # 1/s^2: a period of 1 s

Array = npt.NDArray[np.floating[Any]]


def trap(world: lp.World, pos: Array, vel: Array, force: Array) -> None:
    force -= K * world.mass[:, None] * pos


def report(world: lp.World, step: int) -> None:
    print("step %4d  t = %.3f s  x = %+.6f m" % (step, world.time, float(world.pos[0, 0])))


def main() -> int:
    w = lp.World(integrator="rk4")
    w.add(lp.PythonForce(trap))
    w.spawn([1.0, 0.0, 0.0], mass=2.0)
    w.run(250, 1.0 / 200.0, every=50, callback=report)
    exact = math.cos(math.sqrt(K) * w.time)
    err = abs(float(w.pos[0, 0]) - exact)
    tol = 1e-6 if lp.PRECISION == "double" else 1e-4
    print("x(%.2f s) = %+.9f, closed form %+.9f: |error| = %.1e (tolerance %g)"
          % (w.time, float(w.pos[0, 0]), exact, err, tol))
    return 0 if err <= tol else 1


if __name__ == "__main__":
    sys.exit(main())
