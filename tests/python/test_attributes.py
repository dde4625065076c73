"""Plugin objects refuse attributes they do not have (issue 15, item 5): a misspelt
parameter such as ``plane.restitutoin = 0.9`` used to create a new Python attribute
and leave the C collider as it was, silently. Reference: the class's own parameter
list (its Params and properties): every public name it has can be set, any other
raises AttributeError naming the nearest one, and nothing changes."""
import pickle

import numpy as np
import pytest

import libparticle as lp


def _force(world, pos, vel, force):
    force[:, 1] -= 1.0


def _objects():
    return [lp.Plane(), lp.Sphere(), lp.Box(), lp.Gravity(), lp.Drag(), lp.Wind(),
            lp.Springs(), lp.Flock(radius=1.0), lp.Fluid(1000.0, 0.1, 10.0, 0.1), lp.Mouse(), lp.Emitter(),
            lp.PythonForce(_force)]


@pytest.mark.parametrize("obj", _objects(), ids=lambda o: type(o).__name__)
def test_unknown_public_attribute_is_refused(obj):
    with pytest.raises(AttributeError, match="has no attribute 'no_such_setting'"):
        obj.no_such_setting = 1
    assert not hasattr(obj, "no_such_setting")


def test_misspelt_parameter_names_the_parameter_and_changes_nothing():
    w = lp.World()
    plane = w.add(lp.Plane(restitution=0.5))
    with pytest.raises(AttributeError, match=r"Plane has no attribute 'restitutoin' "
                                             r"\(did you mean 'restitution'\?\)"):
        plane.restitutoin = 0.9
    assert plane.restitution == 0.5
    plane.restitution = 0.9  # the real name still works, before and after w.add
    assert plane.restitution == 0.9


def test_known_names_still_set():
    g = lp.Gravity()
    g.g = (0.0, -1.0, 0.0)
    g.weight = 2.0
    g.enabled = False
    g.group = 3
    assert (g.g, g.weight, g.enabled, g.group) == ((0.0, -1.0, 0.0), 2.0, False, 3)
    f = lp.PythonForce(_force)
    f.fn = _force  # the attributes PythonForce declares (fn, its evaluation time t)
    f.t = 1.5
    with pytest.raises(AttributeError, match="did you mean 'fn'"):
        f.fnn = _force


def test_pickle_and_copy_keep_working():
    w = lp.World()
    w.spawn(np.zeros((2, 3)))
    w.add(lp.Plane(restitution=0.25))
    w2 = pickle.loads(pickle.dumps(w))
    p = [s for s in w2.systems if isinstance(s, lp.Plane)][0]
    assert p.restitution == 0.25
    with pytest.raises(AttributeError):
        p.restitutoin = 0.9
