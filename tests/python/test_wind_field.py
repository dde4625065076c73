"""Wind fields from Python: lp.fields.*, lp.Wind(field=...), field.sample, sums, Python
user fields, snapshots and pickling.

References (VALIDATION.md, "Wind fields"): the Rankine vortex's swirl speed
G r / (2 pi R^2) inside the core and G / (2 pi r) outside; curl noise is
divergence-free; trilinear interpolation is exact on linear fields; a gust is zero
outside its box and while off. Round-off tolerances are for the build's precision."""
import math
import pickle

import numpy as np
import pytest

import libparticle as lp

F32 = lp.REAL == np.float32
ROUND = 2e-5 if F32 else 1e-12


def test_vortex_sample_is_rankine():
    G, R = 3.0, 0.5
    f = lp.fields.Vortex(center=(1, 2, 0), axis=(0, 0, 1), circulation=G, core_radius=R)
    r = np.array([0.1, 0.3, 0.5, 0.8, 2.0, 7.0])
    ang = np.linspace(0, 5, r.size)
    pts = np.stack([1 + r * np.cos(ang), 2 + r * np.sin(ang), np.linspace(-3, 3, r.size)], axis=1)
    w = f.sample(pts)
    want = np.where(r <= R, G * r / (2 * np.pi * R * R), G / (2 * np.pi * r))
    np.testing.assert_allclose(np.linalg.norm(w, axis=1), want, rtol=10 * ROUND)
    # right-handed about +z: along (-sin, cos)
    tang = np.stack([-np.sin(ang), np.cos(ang), 0 * ang], axis=1)
    np.testing.assert_allclose(np.sum(w * tang, axis=1), want, rtol=10 * ROUND)
    assert f.sample((1.2, 2, 0)).shape == (3,)


def test_vortex_tracers_on_circles():
    """Tracers (k/m = 1000) move on circles at the Rankine speed within 0.5%."""
    G, R = 2 * np.pi, 1.0
    w = lp.World(integrator="rk4")
    w.add(lp.Wind(field=lp.fields.Vortex(axis=(0, 0, 1), circulation=G, core_radius=R), k=1000.0))
    r0 = np.array([0.3, 0.7, 1.5, 3.0])
    w.spawn(np.stack([r0, 0 * r0, 0 * r0], axis=1), mass=1.0)
    w.run(4000, 2.5e-4)
    r = np.hypot(w.pos[:, 0], w.pos[:, 1])
    speed = np.hypot(w.vel[:, 0], w.vel[:, 1])
    want = np.where(r <= R, G * r / (2 * np.pi * R * R), G / (2 * np.pi * r))
    np.testing.assert_allclose(speed, want, rtol=5e-3)
    np.testing.assert_allclose(r, r0, rtol=5e-3)


def test_turbulence_divergence_rms_and_seed():
    L = 0.4
    f = lp.fields.Turbulence(amplitude=2.0, length_scale=L, seed=3)
    rng = np.random.default_rng(0)
    p = rng.uniform(0, 10 * L, size=(10000, 3))
    h = L / 100
    grad = np.zeros((p.shape[0], 3, 3))
    for a in range(3):
        e = np.zeros(3)
        e[a] = h
        grad[:, :, a] = (f.sample(p + e) - f.sample(p - e)) / (2 * h)
    div = np.trace(grad, axis1=1, axis2=2)
    ratio = np.sqrt(np.mean(div ** 2) / np.mean(np.sum(grad ** 2, axis=(1, 2))))
    assert ratio < 1e-3, ratio
    big = rng.uniform(0, 200 * L, size=(100000, 3))
    rms = np.sqrt(np.mean(np.sum(f.sample(big) ** 2, axis=1)))
    assert abs(rms - 2.0) < 0.05 * 2.0, rms
    same = lp.fields.Turbulence(amplitude=2.0, length_scale=L, seed=3).sample(p[:100])
    assert np.array_equal(same, f.sample(p[:100]))
    other = lp.fields.Turbulence(amplitude=2.0, length_scale=L, seed=4).sample(p[:100])
    assert np.mean(np.linalg.norm(other - same, axis=1) > 1e-3) > 0.9
    # frozen by default, evolving with a time scale
    assert np.array_equal(f.sample(p[:10], t=0.0), f.sample(p[:10], t=50.0))
    g = lp.fields.Turbulence(amplitude=2.0, length_scale=L, time_scale=0.5, seed=3)
    assert not np.array_equal(g.sample(p[:10], t=0.0), g.sample(p[:10], t=1.0))


def test_grid_linear_exact_and_clamped(tmp_path):
    lo, hi = np.array([-1.0, 0.0, 2.0]), np.array([2.0, 1.0, 3.5])
    M = np.array([[0.5, -2, 0.25], [3, 0, 1], [-1, 0.75, 2]])
    b = np.array([1.0, -0.5, 0.0])
    axes = [np.linspace(lo[a], hi[a], n) for a, n in enumerate((4, 5, 3))]
    X = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    vals = X @ M.T + b
    f = lp.fields.Grid(lo, hi, vals)
    rng = np.random.default_rng(1)
    p = rng.uniform(lo, hi, size=(500, 3))
    np.testing.assert_allclose(f.sample(p), p @ M.T + b, atol=20 * ROUND)
    out = p + rng.choice([-5.0, 0.0, 5.0], size=p.shape)
    np.testing.assert_allclose(f.sample(out), np.clip(out, lo, hi) @ M.T + b, atol=20 * ROUND)
    # from an .npy file
    np.save(tmp_path / "w.npy", vals)
    g = lp.fields.Grid.load(tmp_path / "w.npy", lo, hi)
    assert np.array_equal(g.sample(p), f.sample(p))


def test_gust_zero_outside_and_off():
    f = lp.fields.Gust(velocity=(3, 0, -1), lo=(0, 0, 0), hi=(2, 1, 1), period=2.0, duty=0.25,
                       edge=0.1)
    pts = np.array([[1, 0.5, 0.5], [-0.01, 0.5, 0.5], [1, 1.2, 0.5], [5, 5, 5]])
    on = f.sample(pts, t=4.2)
    assert np.array_equal(on[0], [3, 0, -1])
    assert np.all(on[1:] == 0)
    assert np.all(f.sample(pts, t=5.0) == 0)
    w = lp.World()
    w.add(lp.Wind(field=f, k=2.0))
    w.spawn([[3, 0.5, 0.5], [1, 0.5, 0.5]])
    w.step(1e-3)
    assert np.all(w.vel[0] == 0)
    assert w.vel[1, 0] > 0


def test_python_field_same_trajectory_as_builtin():
    v = lp.fields.Vortex(center=(0.5, -0.25, 0), axis=(0, 0, 1), circulation=3.0, core_radius=0.8)

    def fn(points, t):
        return v.sample(points, t)  # the same numbers as the built-in, through Python

    def run(field):
        w = lp.World(integrator="rk4")
        w.add(lp.Wind(field=field, k=20.0))
        w.spawn([[0.2 * i, 0.1 * i, 0] for i in range(8)], mass=1.0)
        w.run(200, 0.004)
        return w.pos.copy()

    np.testing.assert_array_equal(run(v), run(lp.fields.Python(fn)))


def test_python_field_errors_propagate_and_roll_back():
    def bad(points, t):
        raise KeyError("boom")

    w = lp.World()
    w.add(lp.Wind(field=lp.fields.Python(bad), k=1.0))
    w.spawn([[0, 0, 0]])
    before = w.state_hash()
    with pytest.raises(KeyError):
        w.step(0.01)
    assert w.state_hash() == before
    w2 = lp.World()
    w2.add(lp.Wind(field=lp.fields.Python(lambda p, t: np.zeros((1, 3))), k=1.0))
    w2.spawn([[0, 0, 0], [1, 0, 0]])
    with pytest.raises(ValueError):
        w2.step(0.01)  # returns the wrong shape
    with pytest.raises(lp.ParticleError):
        w2.snapshot()


def test_sum_and_uniform_equivalence():
    a = lp.fields.Uniform((0.5, 0, 0))
    b = lp.fields.Vortex(circulation=2.0, core_radius=0.3)
    s = a + b
    assert isinstance(s, lp.fields.Sum) and len(s.terms()) == 2
    p = np.random.default_rng(2).uniform(-1, 1, (20, 3))
    np.testing.assert_allclose(s.sample(p), a.sample(p) + b.sample(p), atol=ROUND)
    assert sum([a, b]) == s
    # a field wind of a uniform field follows the folded uniform wind
    w1, w2 = lp.World(), lp.World()
    w1.add(lp.Wind(field=lp.fields.Uniform((1, 2, 3)), k=0.7))
    w2.add(lp.Wind(velocity=(1, 2, 3), k=0.7))
    for w in (w1, w2):
        w.spawn([[0, 0, 0], [1, 1, 1]], vel=[[0, 1, 0], [2, 0, 0]])
        w.run(50, 0.01)
    np.testing.assert_allclose(w1.pos, w2.pos, atol=100 * ROUND)
    assert isinstance(lp.Wind(field=b), lp.Wind)
    assert type(lp.Wind((1, 0, 0))) is lp.Wind


def test_bad_input():
    with pytest.raises(ValueError):
        lp.fields.Vortex(core_radius=0)
    with pytest.raises(ValueError):
        lp.fields.Vortex(axis=(0, 0, 0))
    with pytest.raises(ValueError):
        lp.fields.Gust(duty=1.5)
    with pytest.raises(ValueError):
        lp.fields.Gust(lo=(0, 0, 0), hi=(1, 0, 1))
    with pytest.raises(ValueError):
        lp.fields.Turbulence(length_scale=-1)
    with pytest.raises(TypeError):
        lp.fields.Turbulence(seed=1.5)
    with pytest.raises(ValueError):
        lp.fields.Grid((0, 0, 0), (1, 1, 1), np.zeros((2, 2, 3)))
    with pytest.raises(ValueError):
        lp.fields.Grid((0, 0, 0), (1, 1, 1), np.full((2, 2, 2, 3), np.nan))
    with pytest.raises(TypeError):
        lp.fields.Python(3)
    with pytest.raises(TypeError):
        lp.Wind(field="vortex")
    with pytest.raises(ValueError):
        lp.fields.Uniform().sample(np.zeros((4, 2)))
    w = lp.World()
    wind = w.add(lp.Wind(field=lp.fields.Vortex(), k=1.0))
    with pytest.raises(TypeError):
        wind.field = 5
    with pytest.raises(ValueError):
        wind.k = -1
    with pytest.raises(AttributeError):
        wind.velocity


def test_snapshot_and_pickle_roundtrip():
    vals = np.random.default_rng(3).normal(size=(3, 2, 4, 3))
    f = (lp.fields.Vortex(circulation=1.5, core_radius=0.3)
         + lp.fields.Grid((-1, -1, -1), (1, 1, 1), vals)
         + lp.fields.Gust(velocity=(0, 1, 0), period=1.0, duty=0.5)
         + lp.fields.Turbulence(amplitude=0.2, length_scale=0.5, time_scale=2.0, seed=9))
    w = lp.World(integrator="rk4")
    wind = w.add(lp.Wind(field=f, k=3.0))
    w.spawn(np.random.default_rng(4).uniform(-1, 1, (10, 3)))
    w.run(5, 0.01)
    snap = w.snapshot()
    w2 = lp.World()
    w2.restore(snap)
    [sys2] = w2.systems
    assert isinstance(sys2, lp.fields.FieldWind) and sys2.field == f and sys2.k == 3.0
    w3 = pickle.loads(pickle.dumps(w))
    for x in (w, w2, w3):
        x.run(5, 0.01)
    assert w.state_hash() == w2.state_hash() == w3.state_hash()
    # replacing the field takes effect
    wind.field = lp.fields.Uniform((0, 0, 0))
    assert wind.field == lp.fields.Uniform((0, 0, 0))
    np.testing.assert_array_equal(wind.sample([[0, 0, 0]]), [[0, 0, 0]])


def test_scene_wind_fields(tmp_path):
    vals = np.zeros((2, 2, 2, 3))
    vals[..., 1] = 1.0  # an updraft of 1 m/s
    np.save(tmp_path / "updraft.npy", vals)
    text = """
title = "fields"
[world]
integrator = "rk4"
[[particles]]
kind = "list"
pos = [[0.5, 0.5, 0.5], [3, 0, 0]]
[[systems]]
type = "wind"
k = 5.0
field = [{type = "grid", file = "updraft.npy", lo = [0, 0, 0], hi = [1, 1, 1]},
         {type = "vortex", axis = [0, 0, 1], circulation = 1.0, core_radius = 0.2},
         {type = "turbulence", amplitude = 0.1, length_scale = 0.5, seed = 2},
         {type = "gust", velocity = [1, 0, 0], lo = [2, -1, -1], hi = [4, 1, 1], period = 1.0, duty = 0.5}]
"""
    (tmp_path / "s.toml").write_text(text)
    sim = lp.Scene.load(str(tmp_path / "s.toml")).build()
    [wind] = sim.world.systems
    assert isinstance(wind, lp.fields.FieldWind) and len(wind.field.terms()) == 4
    sim.step()
    assert lp.Scene.loads(lp.Scene.load(str(tmp_path / "s.toml")).dumps()).dumps()
    bad = text.replace('"updraft.npy"', '"missing.npy"')
    (tmp_path / "bad.toml").write_text(bad)
    with pytest.raises(lp.SceneError, match="missing.npy"):
        lp.Scene.load(str(tmp_path / "bad.toml")).build()
    with pytest.raises(lp.SceneError, match="core_radius"):
        lp.Scene.loads(text.replace("core_radius = 0.2", "core_radius = -1"))
    with pytest.raises(lp.SceneError, match="type"):
        lp.Scene.loads(text.replace('type = "vortex"', 'type = "tornado"'))
