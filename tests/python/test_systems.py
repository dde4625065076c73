"""Systems from Python: parameters, weight, group, enabled, ownership.

References: exact identities of the force model (DESIGN.md §3): forces combine
linearly with their weights, so two gravities of weight 0.5 are bit-identical to one of
weight 1 (0.5 g is exact in binary and 0.5 g + 0.5 g = g exactly); a system acts only on
particles whose group mask matches; a disabled system is absent."""
import numpy as np
import pytest

import libparticle as lp

RNG = np.random.default_rng(42)
POS = RNG.normal(size=(300, 3))
VEL = RNG.normal(size=(300, 3))
MASS = RNG.uniform(0.5, 2.0, 300)


def run(systems, integrator="rk4", steps=50, groups=1, dt=0.01):
    w = lp.World(integrator=integrator)
    for s in systems:
        w.add(s)
    w.spawn(POS, vel=VEL, mass=MASS, groups=groups)
    w.run(steps, dt)
    return w


@pytest.mark.parametrize("group", [lp.GROUP_ALL, 1])  # folded linear path / apply path
def test_two_half_gravities_equal_one_exactly(group):
    one = run([lp.Gravity(group=group)])
    two = run([lp.Gravity(weight=0.5, group=group), lp.Gravity(weight=0.5, group=group)])
    assert one.state_hash() == two.state_hash()
    assert np.array_equal(one.pos, two.pos)


def test_group_masks_limit_a_system():
    groups = np.where(np.arange(300) % 3 == 0, 2, 1)
    w = run([lp.Gravity(group=2), lp.Drag(0.3, group=4)], groups=groups, integrator="verlet")
    still = groups == 1
    # group 1: no system acts: exact free flight. Verlet with a = 0 does x += h v each
    # step; the same 50 additions in ps_real give bit-identical results
    x, v, h = POS[still].astype(lp.REAL), VEL[still].astype(lp.REAL), lp.REAL.type(0.01)
    for _ in range(50):
        x = x + h * v
    assert np.array_equal(w.pos[still], x) and np.array_equal(w.vel[still], v)
    assert np.all(w.vel[~still][:, 1] < VEL[~still][:, 1])  # gravity pulled group 2 down


def test_disabled_system_does_nothing():
    base = run([])
    g = lp.Gravity(enabled=False)
    assert run([g, lp.Drag(0.5, enabled=False)]).state_hash() == base.state_hash()
    g = lp.Gravity(enabled=False)
    w = lp.World()
    w.add(g)
    w.spawn(np.zeros((1, 3)))
    w.step(0.1)
    assert np.all(w.pos == 0)
    g.enabled = True
    w.step(0.1)
    assert w.pos[0, 1] < 0


def test_parameters_are_settable_and_reach_c():
    w = lp.World()
    g, d, wind = lp.Gravity(), lp.Drag(0.0), lp.Wind((0, 0, 0), k=0.0)
    for s in (g, d, wind):
        w.add(s)
    w.spawn([[0, 0, 0]], vel=[[1, 0, 0]], mass=2.0)
    g.g = (0, 0, -3)
    d.kd = 0.5
    wind.velocity = (0, 4, 0)
    wind.k = 0.25
    # F = m g - kd v + k (w - v) = (0,0,-6) - (0.5,0,0) + (-0.25, 1, 0)
    assert np.allclose(w.force, [[-0.75, 1.0, -6.0]], rtol=0, atol=1e-6)
    assert (g.g, d.kd, wind.velocity, wind.k) == ((0, 0, -3), 0.5, (0, 4, 0), 0.25)
    g.weight = 2.0
    g.group = 0  # acts on nothing now
    assert np.allclose(w.force, [[-0.75, 1.0, 0.0]], rtol=0, atol=1e-6)


@pytest.mark.parametrize("make, attr, value, exc", [
    (lp.Gravity, "g", (0, np.nan, 0), ValueError), (lp.Gravity, "g", (1, 2), ValueError),
    (lp.Gravity, "g", "abc", TypeError), (lp.Drag, "kd", -1.0, ValueError),
    (lp.Drag, "kd", np.inf, ValueError), (lp.Drag, "kd", "x", TypeError),
    (lp.Wind, "velocity", (np.inf, 0, 0), ValueError), (lp.Wind, "k", -0.1, ValueError),
    (lp.Gravity, "weight", np.nan, ValueError), (lp.Gravity, "group", -1, ValueError),
    (lp.Gravity, "group", 2**32, ValueError), (lp.Gravity, "group", 1.0, TypeError),
    (lp.Gravity, "enabled", "yes", TypeError),
])
@pytest.mark.parametrize("attached", [False, True])
def test_bad_parameters_change_nothing(make, attr, value, exc, attached):
    s = make()
    w = lp.World()
    w.spawn([[0, 0, 0]], vel=[[1, 1, 1]])
    if attached:
        w.add(s)
    before = getattr(s, attr), w.force.copy() if attached else None
    with pytest.raises(exc):
        setattr(s, attr, value)
    assert getattr(s, attr) == before[0]
    if attached:
        assert np.array_equal(w.force, before[1])


def test_bad_constructor_arguments():
    with pytest.raises(ValueError):
        lp.Gravity((0, 0, np.nan))
    with pytest.raises(ValueError):
        lp.Drag(-2)
    with pytest.raises(TypeError):
        lp.Wind(velocity=None)
    with pytest.raises(ValueError):
        lp.Gravity(weight=np.inf)
    with pytest.raises(ValueError):
        lp.Wind(turbulence=-0.5)
    t = lp.Wind(turbulence=0.5)  # the uniform wind plus lp.fields.Turbulence(0.5, 1 m)
    assert isinstance(t, lp.fields.FieldWind)
    assert [type(f).__name__ for f in t.field.terms()] == ["Uniform", "Turbulence"]


def test_one_system_one_world():
    g = lp.Gravity()
    a, b = lp.World(), lp.World()
    assert a.add(g) is g and g.world is a
    with pytest.raises(ValueError):
        b.add(g)
    with pytest.raises(ValueError):
        a.add(g)
    with pytest.raises(ValueError):
        b.remove(g)
    a.remove(g)
    assert g.world is None and a.systems == ()
    b.add(g)
    assert b.systems == (g,)


def test_remove_system_removes_its_force():
    w = lp.World()
    g, d = w.add(lp.Gravity()), w.add(lp.Drag(1.0))
    w.spawn([[0, 0, 0]], vel=[[2, 0, 0]])
    assert w.systems == (g, d)
    w.remove(g)
    assert np.array_equal(w.force, [[-2.0, 0, 0]]) and w.systems == (d,)


def test_parameters_set_before_adding_are_used():
    g = lp.Gravity()
    g.g = (1.0, 0, 0)
    g.weight = 3.0
    w = lp.World()
    w.add(g)
    w.spawn([[0, 0, 0]], mass=2.0)
    assert np.array_equal(w.force, [[6.0, 0, 0]])


def test_repr():
    assert repr(lp.Drag(0.5, weight=2, group=3, enabled=False)) == \
        "Drag(kd=0.5, weight=2.0, group=0x3, enabled=False)"
