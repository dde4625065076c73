"""Self-checks of the peer benchmarks (tools/bench/peers, issue 23): the libparticle side
of each problem at a tiny size, with no peer package (those live in .venv-peers, only for
`make bench-peers`). What they check, and against what:

* integration: libparticle's folded symplectic Euler and the same update written in
  numpy in place end in the same state bit for bit in the double build (1e-4 in the
  float build) (the benchmark's ratio is only meaningful if both compute the same thing);
* flocking: the periodic-bounds emulation (wrap + ghost images) gives every bird exactly
  its minimum-image neighbour count from an O(N^2) brute force, every bird moves by
  exactly its speed and keeps a unit heading (the declaration's rules);
* sph: this script's copy of PySPH's dam_break_2d layout has the example's counts
  (34 x 67 fluid particles), and libparticle's column, at dx = 0.1, collapses (the
  front advances) with a finite state;
* granular: the scene fits its box and the libparticle side reports itself not done
  while lp.Contacts (issue 18) does not exist; once it does, it runs and keeps every
  circle in the box.
Tolerances are exact (bit-for-bit or integer counts) except the unit steps (1e-12;
1e-5 in the float build)."""
import os
import sys

import numpy as np

PEERS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools", "bench",
                     "peers")
sys.path.insert(0, os.path.abspath(PEERS))

import integration  # noqa: E402
import flocking  # noqa: E402
import granular  # noqa: E402
import sph_dam_break  # noqa: E402


def test_integration_libparticle_equals_numpy_bit_for_bit():
    rows = integration.bench(500, reps=1, peers=False)
    by = {r["code"]: r for r in rows}
    # double: the same expression in the same order gives the same bits; PRECISION=float:
    # libparticle's state is single precision (relative round-off ~6e-8 per operation)
    tol = 0.0 if integration.lp.PRECISION == "double" else 1e-4
    assert by["numpy in place"]["diff"] <= tol
    assert by["libparticle, guard on"]["diff"] == 0.0
    assert integration.main(["--quick"]) == 0


def test_flocking_periodic_emulation_is_exact():
    assert flocking.check_emulation() == []
    # the brute force itself sees across the edges: two birds 1 apart through x = 0
    x = np.array([[0.5, 50.0], [99.5, 50.0], [50.0, 50.0]])
    assert list(flocking.periodic_counts(x, 100.0, 1.0)) == [1, 1, 0]


def test_flocking_quick_runs():
    assert flocking.main(["--quick"]) == 0


def test_sph_layout_is_the_examples():
    fx, fy, tx, ty = sph_dam_break.layout(0.03)
    assert len(fx) == 34 * 67
    assert abs(fx.min() - 0.03) < 1e-12 and abs(fx.max() - 1.03) < 1e-12
    assert abs(fy.max() - 2.03) < 1e-12
    # four layers outside the tank's faces, none inside
    inside = (tx > 1e-9) & (tx < 4 - 1e-9) & (ty > 1e-9)
    assert not inside.any()
    assert abs(tx.min() + 0.09) < 1e-9 and abs(ty.min() + 0.09) < 1e-9


def test_sph_quick_collapses():
    r = sph_dam_break.run_libparticle(0.1, 0.3 / sph_dam_break.TS)
    assert r["finite"]
    assert r["Z"][-1] > r["Z"][0] + 0.05


def test_granular_scene_and_libparticle_side():
    assert granular.main(["--quick"]) == 0
    r = granular.libparticle_side(100, 5)
    if hasattr(granular.lp, "Contacts"):  # issue 18 landed: the side runs, keeps the box
        assert r is not None and r["inside"] == 1.0
    else:
        assert r is None
