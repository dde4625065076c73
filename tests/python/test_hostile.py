"""Hostile input from Python, round two (issue 16): each reproduction of the adversarial
pass is a test here.

References: the memory bound of a load is the C library's documented formula
(snapshot.h: 16 bytes per snapshot byte + what the world holds + 1 MiB), checked
through the bytes the world's own heap hands out (World._memory, exact counts); "nothing
changed" is the snapshot bytes before and after, compared exactly; the numbers of a
refused call are compared bit for bit.
"""
import struct
import threading

import numpy as np
import pytest

import libparticle as lp
from libparticle import ffi, lib

from conftest import resealed


def _slot_bomb(nslots):
    """An empty world with 17 plugin columns of 4096 bytes, given `nslots` retired slots
    (4 bytes of snapshot each): on the old loader every slot cost a 70 KB row."""
    w = lp.World(capacity=1)
    idx = ffi.new("int *")
    with w._lock:
        for c in range(17):
            assert lib.ps_world_add_column(w._w, b"col%c" % (97 + c), 4096, idx) == lib.PS_OK
    b = bytearray(w.snapshot())
    b[40:44] = struct.pack("<I", nslots)  # payload: u64 count, then u32 nslots
    b += b"\xff" * (4 * nslots)
    return resealed(b)


@pytest.mark.parametrize("nslots", [1000, 20000])
def test_restore_of_a_slot_bomb_is_refused_within_the_bound(nslots):
    data = _slot_bomb(nslots)
    w = lp.World()
    w.spawn([[1.0, 2.0, 3.0]])
    w._set_memory_limit(256 << 20)  # a broken loader fails here, not the machine
    before = w.snapshot()
    with pytest.raises(lp.CapacityError, match="limit"):
        w.restore(data)
    assert w.snapshot() == before


def test_restore_takes_a_limit():
    w = lp.World()
    w.spawn(np.arange(300.0).reshape(100, 3))
    data = w.snapshot()
    with pytest.raises(lp.CapacityError, match="limit"):
        w.restore(data, max_bytes=10_000)
    assert w.snapshot() == data
    w.restore(data, max_bytes=64 << 20)
    assert w.snapshot() == data
    w.restore(data)
    for bad in (0, -1):
        with pytest.raises(ValueError):
            w.restore(data, max_bytes=bad)
    for bad in (1.5, "10", True):
        with pytest.raises(TypeError):
            w.restore(data, max_bytes=bad)


def test_refused_set_mass_writes_nothing():
    """A denormal mass (1/m infinite) in a batch: the whole batch is refused before any
    row is written (the C batch setter validates every value, then commits)."""
    w = lp.World()
    ids = w.spawn(np.zeros((3, 3)), mass=[1.0, 1.5, 2.5])
    before = w.snapshot()
    tiny = 1e-310 if lp.PRECISION == "double" else 1e-40
    with pytest.raises(lp.ParticleError):
        w.set_mass(ids[:2], [2.0, tiny])
    assert w.snapshot() == before
    w.set_mass(ids[:2], [2.0, 3.0])
    assert list(w.mass) == [2.0, 3.0, 2.5]


# ---- threads: every read of the C world goes through the world's lock ------------------

def test_reads_race_a_restore_in_another_thread():
    """One thread restores (freeing the C world it replaces) while another reads every
    property that touches C. Before the lock covered them, ASan reported a
    heap-use-after-free in ps_world_count; here nothing may raise or crash, and each
    read is a value one of the two states has (the reference: the two states' own
    values, exact)."""
    w = lp.World(substeps=2)
    w.spawn(np.arange(30.0).reshape(10, 3))
    a = w.snapshot()
    w.step(0.01)
    w.spawn([[1.0, 1.0, 1.0]])
    b = w.snapshot()
    allowed_len, allowed_steps = {10, 11}, {0, 1}
    stop = threading.Event()
    errors = []

    def restorer():
        try:
            for k in range(300):
                w.restore(a if k % 2 else b)
        except BaseException as exc:  # noqa: B902
            errors.append(exc)
        finally:
            stop.set()

    def reader():
        try:
            for _ in range(20000):  # bounded, whatever the restorer does
                if stop.is_set():
                    break
                assert len(w) in allowed_len
                assert w.steps in allowed_steps
                assert w.integrator == "verlet" and w.substeps == 2 and w.guard
                assert w.capacity >= 10 and w.time >= 0.0
                assert w.pos.shape[0] in allowed_len
        except BaseException as exc:  # noqa: B902
            errors.append(exc)

    threads = [threading.Thread(target=restorer), threading.Thread(target=reader)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not errors, errors


def test_the_c_world_needs_the_lock():
    """The mechanism: World._w answers only to the thread holding the world's lock."""
    w = lp.World()
    with pytest.raises(RuntimeError, match="lock"):
        w._w
    with w._lock:
        assert lib.ps_world_count(w._w) == 0


# ---- PythonForce ---------------------------------------------------------------------

def test_python_force_cannot_resize_its_force_array():
    """fn gets a view of the buffer C reads n rows from: resizing it raises (numpy
    refuses to resize an array that does not own its data) and the step is refused."""
    w = lp.World()
    w.spawn(np.zeros((50, 3)))

    def fn(world, pos, vel, force):
        force.resize((1, 3), refcheck=False)

    w.add(lp.PythonForce(fn))
    before = w.snapshot()
    with pytest.raises(ValueError):
        w.step(0.01)
    assert w.snapshot() == before


def test_python_force_cannot_write_the_world():
    """world.pos = ... inside the callback is refused (BusyError) like every change."""
    w = lp.World()
    w.spawn(np.zeros((4, 3)))
    calls = []

    def fn(world, pos, vel, force):
        calls.append(1)
        world.pos = np.ones((4, 3))

    w.add(lp.PythonForce(fn))
    with pytest.raises(lp.BusyError):
        w.step(0.01)
    assert calls and (w.pos == 0).all()


def _force(world, pos, vel, force):
    force[:, 1] -= 1.0


def test_python_force_snapshot_bytes_hold_no_address():
    """The same world with a PythonForce saves to the same bytes in two processes (the
    handle is the C system's state, not its params)."""
    from conftest import run_python
    code = ("import hashlib, numpy as np, libparticle as lp\n"
            "w = lp.World(); w.spawn(np.zeros((3, 3)))\n"
            "w.add(lp.PythonForce(lambda w, p, v, f: None)); w.step(0.01)\n"
            "print(hashlib.sha256(w.snapshot()).hexdigest())\n")
    first, second = run_python(code).strip(), run_python(code).strip()
    assert first == second and len(first) == 64
    w = lp.World()
    w.spawn(np.zeros((3, 3)))
    w.add(lp.PythonForce(_force))
    w.step(0.01)
    data = w.snapshot()
    v = w.vel.copy()
    w.step(0.01)
    w.restore(data)  # the handle is bound again: the force still acts
    w.step(0.01)
    assert np.array_equal(w.vel[:, 1], v[:, 1] - 0.01)


# ---- scenes and the command line -----------------------------------------------------

_HEAD = 'title = "hostile"\n[world]\ndt = 0.01\nsteps = 1\n'
_HOSTILE_SCENES = {
    "deep": _HEAD + '[[particles]]\nkind = "list"\npos = ' + "[" * 5000 + "]" * 5000 + "\n",
    "huge_grid": _HEAD + '[[particles]]\nkind = "grid"\ncounts = [1000, 1000, 200]\n'
                 'spacing = 0.01\n',
    "huge_capacity": 'title = "hostile"\n[world]\ndt = 0.01\ncapacity = 2147483647\n',
    "many_sets": _HEAD + ''.join('[[particles]]\nkind = "random"\ncount = 10000000\n'
                                 for _ in range(5)),
    "huge_fluid": _HEAD + '[[particles]]\nkind = "fluid_block"\nlo = [0, 0, 0]\n'
                  'hi = [1000, 1000, 1000]\nspacing = 1e-3\nrest_density = 1000.0\n',
    "escaping_gif": _HEAD + '[output]\ngif = "../../escaped.gif"\n',
    "absolute_gif": _HEAD + '[output]\ngif = "/tmp/libparticle_escaped_%d.gif"\n',
    "wrong_extension": _HEAD + '[output]\ngif = "notes.txt"\n',
    "not_toml": "[[[ this is not toml",
}


@pytest.mark.parametrize("name", sorted(_HOSTILE_SCENES))
def test_cli_turns_hostile_scenes_into_one_line(name, tmp_path):
    """Each hostile scene: a non-zero exit, exactly one line on stderr, no traceback,
    nothing written outside the output directory, within a bounded time."""
    import os
    import subprocess
    import sys
    from conftest import PYPATH
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    text = _HOSTILE_SCENES[name]
    if "%d" in text:
        text = text % os.getpid()
    scene = work / ("%s.toml" % name)
    scene.write_text(text)
    env = dict(os.environ, PYTHONPATH=PYPATH + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-m", "libparticle", "run", str(scene), "--quiet",
                        "--no-progress", "--out", str(work / "explicit.gif")],
                       capture_output=True, text=True, cwd=work, env=env, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert r.returncode != 0, r.stdout
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "escaped.gif").exists()
    assert not os.path.exists("/tmp/libparticle_escaped_%d.gif" % os.getpid())


def test_scene_outputs_stay_in_the_output_directory(tmp_path):
    """A scene's own file names go under out_dir; an explicit path goes where it says."""
    sc = lp.Scene.loads(_HEAD + '[[particles]]\nkind = "list"\npos = [[0, 1, 0]]\n'
                        '[output]\ngif = "sub/x.gif"\nsize = [32, 32]\n')
    out = tmp_path / "out"
    (out / "sub").mkdir(parents=True)
    sc.build().run(out_dir=str(out))
    assert (out / "sub" / "x.gif").exists() and (out / "sub" / "x.png").exists()
    for bad in ('"../x.gif"', '"/tmp/x.gif"', '"a/../../x.gif"', '"x.exe"'):
        with pytest.raises(lp.SceneError):
            lp.Scene.loads(_HEAD + "[output]\ngif = %s\n" % bad)
    # a symbolic link inside the output directory that points out of it
    import os
    os.symlink(str(tmp_path), str(out / "link"))
    sc = lp.Scene.loads(_HEAD + '[[particles]]\nkind = "list"\npos = [[0, 1, 0]]\n'
                        '[output]\ngif = "link/y.gif"\nsize = [32, 32]\n')
    with pytest.raises(lp.SceneError, match="leaves the output directory"):
        sc.build().run(out_dir=str(out))
    assert not (tmp_path / "y.gif").exists()


def test_scene_particle_budget(tmp_path):
    """The budget is checked before anything is allocated, and max_particles moves it."""
    text = _HEAD + '[[particles]]\nkind = "grid"\ncounts = [10, 10, 1]\nspacing = 0.1\n'
    sc = lp.Scene.loads(text)
    assert sc.budget() == (100, 100)
    with pytest.raises(lp.SceneError, match="limit of 99"):
        sc.build(max_particles=99)
    assert len(sc.build(max_particles=100).world) == 100
    big = lp.Scene.loads(_HOSTILE_SCENES["huge_grid"])
    assert big.budget()[0] == 200_000_000
    with pytest.raises(lp.SceneError, match="--max-particles"):
        big.build()


def test_unknown_gsl_stepper_is_not_called_missing_gsl():
    """gsl:msadams is a GSL stepper libparticle refuses (docs/integrators.md): in a GSL
    build the reason is that, not 'needs GSL: this build has none' (what World and the
    snapshot loader said); an unknown gsl: name is unknown."""
    w = lp.World()
    data = bytearray(w.snapshot())
    at = bytes(data).index(b"verlet")
    forged = resealed(bytes(data[:at - 4]) + struct.pack("<I", 11) + b"gsl:msadams"
                      + bytes(data[at + 6:]))
    with pytest.raises(lp.ParticleError) as e:
        w.restore(forged)
    assert isinstance(e.value, lp.UnsupportedError)
    if lp.HAVE_GSL:
        assert "needs GSL" not in str(e.value) and "not offered" in str(e.value), e.value
        with pytest.raises(lp.UnsupportedError) as e2:
            lp.World(integrator="gsl:msadams")
        assert "needs GSL" not in str(e2.value) and "not offered" in str(e2.value)
        with pytest.raises(ValueError, match="unknown"):
            lp.World(integrator="gsl:zz")
    else:
        assert "GSL" in str(e.value)
    assert w.snapshot() == bytes(data)
