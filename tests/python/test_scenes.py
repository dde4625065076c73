"""Scene files, the `run` / `scenes` / `gallery` commands and the renderer (issue 10).

References (issue 10's acceptance; docs/scenes.md is the format):
- every bundled scene runs by name with a small step count and its last frame shows
  particles: pixels whose palette index is a particle colour (1..PARTICLE_LAST in
  render.PALETTE), not background, lines or the colour bar -- a blank frame fails;
- bad scene files give one clear line on stderr naming the file, the line and the key
  path, a non-zero exit status and no traceback (checked in a fresh interpreter);
- round trip: a scene built in Python, written as TOML and read back, is equal and
  gives the same state hash after n steps, bit for bit (same build, same inputs);
- rendering is deterministic: the same run writes byte-identical files;
- the mouse script: the mouse spring pulls the held particle to the pointer (a damped
  spring of rest length 0, tolerance from its decay), and release stops it.
"""
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import libparticle as lp
from conftest import PYPATH, ROOT
from libparticle import render
from libparticle.__main__ import main
from libparticle.scene import (COLLIDER_KEYS, OUTPUT_KEYS, PARTICLE_KEYS, SYSTEM_KEYS,
                               WORLD_KEYS, Scene, SceneError, bundled)

HAVE_FLUID = hasattr(lp, "Fluid") and hasattr(lp, "fluid_block")
NEEDS = {"dam_break": HAVE_FLUID}


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    """Every test runs in its own directory: a scene's relative output paths land there."""
    monkeypatch.chdir(tmp_path)


def particle_pixels(path):
    """Pixels of the last GIF frame whose palette index is a particle colour."""
    with Image.open(path) as im:
        im.seek(im.n_frames - 1)
        a = np.asarray(im)
        frames = im.n_frames
    return int(((a >= 1) & (a <= render.PARTICLE_LAST)).sum()), frames


def cli(*args, timeout=120):
    env = dict(os.environ)
    env["PYTHONPATH"] = PYPATH + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "libparticle", *args], capture_output=True,
                          text=True, env=env, timeout=timeout)


def test_the_bundled_scenes_are_there():
    names = set(bundled())
    assert {"fountain", "wind", "cloth", "flock", "dam_break", "kitchen_sink"} <= names


@pytest.mark.parametrize("name", sorted(bundled()))
def test_each_bundled_scene_runs_by_name_and_shows_particles(name, tmp_path, capsys):
    if not NEEDS.get(name, True):
        pytest.skip("%s needs lp.Fluid and lp.fluid_block (the fluid plugin), not in this "
                    "build yet" % name)
    out = tmp_path / (name + ".gif")
    assert main(["run", name, "--steps", "12", "--out", str(out), "--no-progress",
                 "--size", "160x120"]) == 0
    text = capsys.readouterr().out
    assert "particles:" in text and "particle-steps/s" in text and "drift" in text
    n, frames = particle_pixels(out)
    assert frames >= 1
    assert n >= 20, "the last frame of %s shows %d particle pixels" % (name, n)
    with Image.open(out.with_suffix(".png")) as im:
        assert im.size == (160, 120)


def test_run_in_a_fresh_interpreter_prints_the_summary(tmp_path):
    out = tmp_path / "f.gif"
    r = cli("run", "fountain", "--steps", "20", "--out", str(out), "--save",
            str(tmp_path / "s.npz"), "--energy", str(tmp_path / "e.png"))
    assert r.returncode == 0, r.stderr
    for word in ("particles:", "20 steps", "particle-steps/s", "energy:", "hash 0x", str(out)):
        assert word in r.stdout
    assert "Traceback" not in r.stderr
    s = np.load(tmp_path / "s.npz")
    # states at steps 0, 10, 20 ([output] states_every defaults to 10)
    assert s["step"].tolist() == [0, 10, 20]
    assert s["offsets"][-1] == len(s["ids"]) == len(s["pos"]) == s["count"].sum()
    assert s["count"][0] == 0 and s["count"][-1] > 0          # the fountain fills up
    with Image.open(tmp_path / "e.png") as im:
        assert im.size == (480, 300)


BAD = [
    # (file text, what the one line must name)
    ("[world]\ndt = 0.01\nstpes = 10\n", ["bad.toml:3", "world.stpes", "unknown key"]),
    ("[world]\ndt = \"fast\"\n", ["bad.toml:2", "world.dt", "expected a number"]),
    ("[[particles]]\nkind = \"random\"\ncount = -5\n",
     ["bad.toml:3", "particles[0].count", "integer >= 0", "-5"]),
    ("[[systems]]\ntype = \"gravity\"\n\n[[systems]]\ntype = \"drag\"\nkd = [1, 2]\n",
     ["bad.toml:6", "systems[1].kd", "expected a number"]),
    ("[[systems]]\ntype = \"antigravity\"\n", ["bad.toml:2", "systems[0].type", "gravity"]),
    ("[[colliders]]\ntype = \"plane\"\nrestitution = 1.5\n",
     ["bad.toml:3", "colliders[0].restitution", "<= 1"]),
    ("[output]\nsize = [480]\n", ["bad.toml:2", "output.size", "array of 2"]),
    ("[world\ndt = 1\n", ["bad.toml", "not valid TOML", "line 1"]),
    ("flavour = 1\n", ["bad.toml:1", "flavour", "unknown key"]),
    ("[[systems]]\ntype = \"mouse\"\nscript = [{ at = 1.0, grab = [0, 0, 0], move = [1, 1, 1] }]\n",
     ["bad.toml:3", "systems[0].script", "exactly one of"]),
    ("[[particles]]\nkind = \"list\"\npos = [[0, 0, 0]]\n\n[[systems]]\ntype = \"springs\"\n"
     "pairs = [[0, 3]]\n", ["bad.toml:7", "systems[0].pairs", "past the 1 particles"]),
]


@pytest.mark.parametrize("text, words", BAD)
def test_bad_scene_files_give_one_clear_line(tmp_path, capsys, text, words):
    # in this process: an exception escaping main() would fail the test (a traceback)
    p = tmp_path / "bad.toml"
    p.write_text(text)
    assert main(["run", str(p), "--out", str(tmp_path / "x.gif")]) != 0
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and out == "", err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert not (tmp_path / "x.gif").exists()


def test_bad_scene_file_from_the_command_line(tmp_path):
    """The same through `python -m libparticle`: exit status 2, one line, no traceback."""
    p = tmp_path / "bad.toml"
    p.write_text(BAD[2][0])
    r = cli("run", str(p))
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "particles[0].count" in r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""


def test_missing_file_gives_one_clear_line(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml")]) != 0
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "nope.toml" in lines[0] and "no such scene" in lines[0]
    assert "fountain" in lines[0]  # the bundled scenes are listed


def test_errors_from_python_name_the_key():
    sc = Scene()
    with pytest.raises(SceneError, match=r"systems\[0\]\.kd: expected a number"):
        sc.add_system("drag", kd="x")
    with pytest.raises(SceneError, match=r"particles\[0\]: missing key 'count'"):
        sc.add_particles("random")
    with pytest.raises(SceneError, match=r"colliders\[0\]\.hi: expected hi > lo"):
        sc.add_collider("box", lo=[0, 0, 0], hi=[1, 0, 1])
    assert sc == Scene()  # refused additions changed nothing
    # a range only the class knows about: reported at build time, with the key
    sc.add_system("flock", radius=1.0, k_nearest=3, max_speed=1.0, min_speed=2.0)
    with pytest.raises(SceneError, match=r"systems\[0\].*min_speed"):
        sc.build()


def python_scene():
    """A scene made in Python with every particle kind and most systems."""
    sc = Scene(title="everything", description="round trip", world={
        "integrator": "rk4", "dt": 0.01, "substeps": 2, "steps": 40, "seed": 9})
    sc.add_particles("list", pos=[[0.1, 1.0, 0.0], [0.3, 1.2, 0.1]], vel=[0.5, 0.0, 0.0],
                     mass=[1.0, 2.5], groups=1)
    sc.add_particles("random", count=30, shape="sphere", center=[0, 2, 0], radius=0.5,
                     vel_spread=1.0, seed=17, groups=2)
    sc.add_particles("grid", origin=[-1, 0.5, 0], counts=[3, 2, 2], spacing=[0.2, 0.25, 0.3],
                     pinned=[0, 5])
    sc.add_particles("chain", n=5, start=[1, 2, 0], end=[2, 2, 0], ks=40.0, kd=0.1, pin="both")
    sc.add_particles("cloth", nx=4, ny=3, spacing=0.1, origin=[-2, 2, 0], ks=[80, 30, 8],
                     pin=["top"], groups=4)
    sc.add_system("gravity", g=[0, -9.81, 0], group=3)
    sc.add_system("drag", kd=0.05)
    sc.add_system("wind", velocity=[1.0, 0.0, 0.5], k=0.02, weight=0.5)
    sc.add_system("springs", pairs=[[0, 1], [2, 3]], ks=[10.0, 20.0], kd=0.1)
    sc.add_system("emitter", rate=90.0, pos=[0, 0.5, 0], vel=[0, 3, 0], spread=0.5,
                  lifetime=0.2, radius=0.05)
    sc.add_system("mouse", ks=30.0, kd=1.0, group=4, script=[
        {"at": 0.05, "grab": [-1.8, 1.8, 0.0], "radius": 0.5},
        {"at": 0.1, "move": [-1.5, 1.5, 0.3], "over": 0.1}, {"at": 0.3, "release": True}])
    sc.add_system("flock", k_coherence=0.2, k_alignment=0.3, radius=0.5, group=2,
                  max_speed=3.0)
    sc.add_collider("plane", restitution=0.5, friction=0.2)
    sc.add_collider("sphere", center=[0, 3, 0], radius=0.3, restitution=0.8)
    sc.add_collider("box", lo=[-5, -1, -5], hi=[5, 6, 5])
    sc.set_output(gif="x.gif", every=5, camera={"projection": "perspective",
                                                "eye": [0, 2, 6]}, color="group")
    return sc


def test_toml_round_trip_gives_the_same_scene_and_hash(tmp_path):
    sc = python_scene()
    path = sc.save(str(tmp_path / "everything.toml"))
    back = Scene.load(path)
    assert back == sc
    assert Scene.loads(back.dumps()) == sc  # and again
    a, b = sc.build(), back.build()
    ra, rb = a.run(out=str(tmp_path / "a.gif")), b.run(out=str(tmp_path / "b.gif"))
    assert ra["steps"] == 40 and ra["particles"] > 60
    assert ra["hash"] == rb["hash"] == a.world.state_hash() == b.world.state_hash()
    assert a.world.steps == 40 and len(a.world) == len(b.world)


def test_bundled_scenes_round_trip():
    for name, path in bundled().items():
        sc = Scene.load(path)
        assert Scene.loads(sc.dumps(), source=name) == sc, name


def test_floats_survive_the_writer_exactly():
    vals = [0.1, 1 / 3, 1e-300, 2.5e300, -0.0, 123456789.123456789, 5e-324]
    sc = Scene(world={"dt": 1 / 60})
    sc.add_particles("list", pos=[[v, v, v] for v in vals])
    back = Scene.loads(sc.dumps())
    assert back.to_dict()["particles"][0]["pos"] == [[v, v, v] for v in vals]
    assert back.world["dt"] == 1 / 60


def test_runs_are_deterministic(tmp_path):
    paths = []
    for k in range(2):
        gif = tmp_path / ("k%d.gif" % k)
        r = Scene.load("kitchen_sink").build().run(steps=30, out=str(gif), size=(120, 90))
        paths.append((gif, r["hash"]))
    assert paths[0][1] == paths[1][1]
    assert paths[0][0].read_bytes() == paths[1][0].read_bytes()


def test_scripted_mouse_pulls_and_releases():
    # a free particle, no gravity: the mouse spring (ks 200, kd 20, m 1: overdamped,
    # slowest decay rate (kd - sqrt(kd^2 - 4 ks m)) / 2 m = 10/s) is at the pointer to
    # within 1e-3 m within 1 s of the glide's end, and free after the release
    sc = Scene(world={"dt": 0.01, "steps": 250})
    sc.add_particles("list", pos=[[0.0, 0.0, 0.0]])
    sc.add_system("mouse", ks=200.0, kd=20.0, script=[
        {"at": 0.1, "grab": [0.0, 0.0, 0.0], "radius": 0.1},
        {"at": 0.2, "move": [1.0, 2.0, 0.0], "over": 0.5},
        {"at": 2.0, "release": True}])
    sim = sc.build()
    m = sim.mice[0]
    for _ in range(190):
        sim.step()
    assert m.held is not None and m.pointer == (1.0, 2.0, 0.0)
    assert np.abs(sim.world.pos[0] - [1.0, 2.0, 0.0]).max() < 1e-3
    for _ in range(20):
        sim.step()
    assert m.held is None
    v = np.array(sim.world.vel[0])
    sim.step()
    assert np.array_equal(sim.world.vel[0], v)  # no force at all after the release


def test_scenes_command_lists_them(capsys):
    assert main(["scenes"]) == 0
    text = capsys.readouterr().out
    for name in bundled():
        assert name in text


def test_gallery_writes_small_pictures(tmp_path, capsys):
    assert main(["gallery", str(tmp_path), "--only", "fountain", "cloth"]) == 0
    for name in ("fountain", "cloth"):
        gif = tmp_path / (name + ".gif")
        assert gif.stat().st_size < 1 << 20
        with Image.open(gif) as im:
            assert im.size == (200, 200) and 1 < im.n_frames <= 40
        n, _ = particle_pixels(gif)
        assert n >= 20
        assert (tmp_path / (name + ".png")).exists()


def test_docs_describe_every_key():
    text = open(os.path.join(ROOT, "docs", "scenes.md"), encoding="utf-8").read()
    keys = set(WORLD_KEYS) | set(OUTPUT_KEYS)
    names = set()  # kinds and types: values, written `"cloth"`
    for table in (PARTICLE_KEYS, SYSTEM_KEYS, COLLIDER_KEYS):
        names |= set(table)
        for sub in table.values():
            keys |= set(sub)
    missing = sorted(k for k in keys if "`%s`" % k not in text)
    missing += sorted(k for k in names if '`"%s"`' % k not in text)
    assert not missing, "docs/scenes.md does not mention %s" % missing


# ---- the renderer ------------------------------------------------------------------

def test_cameras_project_as_documented():
    p = np.array([[1.0, 2.0, 3.0]])
    assert render.Camera("xy").project(p)[0].tolist() == [[1.0, 2.0]]
    assert render.Camera("xz").project(p)[0].tolist() == [[1.0, -3.0]]
    assert render.Camera("zy").project(p)[0].tolist() == [[3.0, 2.0]]
    cam = render.Camera("perspective", eye=(0, 0, 10), target=(0, 0, 0), fov=90)
    uv, near, front = cam.project(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 5], [0, 0, 20.0]]))
    # fov 90: tan(45 deg) = 1, so u = x / depth: (0, 0), (0.1, 0), (0, 0.2); behind: not in front
    assert np.allclose(uv[:3], [[0, 0], [0.1, 0], [0, 0.2]], atol=1e-15)
    assert front.tolist() == [True, True, True, False]
    assert near[2] > near[0]  # nearer the eye
    with pytest.raises(ValueError):
        render.Camera("perspective")
    with pytest.raises(ValueError):
        render.Camera("isometric")


def test_springs_colliders_and_groups_are_drawn():
    w = lp.World()
    ids, springs = lp.cloth(w, 6, 5, 0.2, origin=(-0.5, 1.0, 0.0))
    floor = w.add(lp.Plane(point=(0, 0, 0)))
    ball = w.add(lp.Sphere(center=(0.5, 0.3, 0), radius=0.2))
    w.spawn([[0.0, 0.5, 0.0]], groups=8)
    im = render.draw(w, size=(120, 100), springs=[springs], colliders=[floor, ball],
                     color="group")
    a = np.asarray(im)
    assert (a == render.SPRING).sum() > 50 and (a == render.COLLIDER).sum() > 50
    assert (a == render._GROUP0).sum() > 0       # group 1 (the cloth): first colour
    assert (a == render._GROUP0 + 3).sum() > 0   # group 8: bit 3


def test_energy_plot():
    t = np.linspace(0, 1, 50)
    im = render.plot_energy(t, np.sin(t) ** 2, np.cos(t) ** 2)
    a = np.asarray(im)
    assert im.size == (480, 300) and len(np.unique(a.reshape(-1, 3), axis=0)) > 4
    with pytest.raises(ValueError):
        render.plot_energy(t, t[:3], t)
