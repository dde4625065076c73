"""A projectile under gravity, checked against the closed form.

    x(t) = x0 + v0 t,   y(t) = y0 + v0y t - g t^2 / 2

Velocity Verlet (the default integrator) integrates a constant force exactly, so the
only difference is rounding: 1e-9 m in double, 1e-3 m in float (4-byte reals).
Run: python examples/python/projectile.py (exits 1 if the check fails)."""
import sys

import numpy as np

import libparticle as lp


def main() -> int:
    w = lp.World(integrator="verlet")
    w.add(lp.Gravity(g=(0.0, -9.81, 0.0)))
    ids = w.spawn([[0.0, 10.0, 0.0], [0.0, 0.0, 0.0]], vel=[[2.0, 0.0, 0.0], [3.0, 12.0, 0.0]])
    w.run(60, 1.0 / 60.0)
    t = w.time
    x0 = np.array([[0.0, 10.0, 0.0], [0.0, 0.0, 0.0]])
    v0 = np.array([[2.0, 0.0, 0.0], [3.0, 12.0, 0.0]])
    expect = x0 + v0 * t + 0.5 * np.array([0.0, -9.81, 0.0]) * t * t
    err = float(np.abs(w.pos[w.rows(ids)] - expect).max())
    tol = 1e-9 if lp.PRECISION == "double" else 1e-3
    print("t = %.4f s: positions %s; |error| = %.2e m (tolerance %g)"
          % (t, np.round(w.pos, 4).tolist(), err, tol))
    return 0 if err <= tol else 1


if __name__ == "__main__":
    sys.exit(main())
