"""Scenes: a whole simulation described as data (TOML files, docs/scenes.md).

    import libparticle as lp
    sc = lp.Scene.load("fountain")             # a bundled scene by name, or a path
    sim = sc.build()                           # a World with its particles and systems
    result = sim.run(out="fountain.gif")       # steps, pictures, states; a summary

    sc = lp.Scene(title="two balls", world={"dt": 0.01, "steps": 100})
    sc.add_particles("list", pos=[[0, 1, 0], [1, 2, 0]])
    sc.add_system("gravity")
    sc.add_collider("plane", restitution=0.8)
    sc.save("balls.toml")                      # and lp.Scene.load("balls.toml") again

Every key is checked when the scene is made (from a file or from Python): unknown keys
and wrong types raise :class:`SceneError`, whose message names the file, the line
(when it can be found), the key path (``systems[2].kd``) and what was expected.
Building then creates the systems through the Python classes (lp.Gravity...), which
check ranges once more.
"""
import math
import os
import time as _time
import tomllib

import numpy as np

__all__ = ["Scene", "Simulation", "SceneError", "bundled", "find_scene", "dumps",
           "SYSTEM_KEYS", "COLLIDER_KEYS", "PARTICLE_KEYS", "WORLD_KEYS", "OUTPUT_KEYS"]

SCENES_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scenes")

#: The most particles (or rows of [world] capacity) a scene may ask for, checked before
#: anything is allocated: Scene.build(max_particles=...), the CLI's --max-particles.
MAX_PARTICLES = 2_000_000
#: Memory a scene's world takes per row, about (columns, integrator scratch, guard,
#: springs of a cloth): the estimate quoted with the particle budget.
BYTES_PER_PARTICLE = 600


class SceneError(ValueError):
    """A scene that cannot be used. ``source`` (file), ``path`` (key path, e.g.
    ``systems[2].kd``), ``line`` (1-based, or None) and ``reason``; str() is one line."""

    def __init__(self, source, path, reason, line=None):
        self.source, self.path, self.reason, self.line = source, path, reason, line
        where = source if line is None else "%s:%d" % (source, line)
        super().__init__("%s: %s%s" % (where, path + ": " if path else "", reason))


class _Bad(Exception):
    """A value check failed (the message says what was expected)."""


def _path_str(path):
    out = ""
    for p in path:
        out += "[%d]" % p if isinstance(p, int) else ("." if out else "") + p
    return out


def _desc(v):
    if isinstance(v, bool):
        return "the boolean %s" % ("true" if v else "false")
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return "the string %r" % v if len(v) < 40 else "a string"
    if isinstance(v, list):
        return "an array of %d" % len(v)
    if isinstance(v, dict):
        return "a table"
    return type(v).__name__


# ---- value checks: each takes a value and returns it normalised, or raises _Bad --------

def _is_num(v):
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(
        v, (bool, np.bool_))


def num(lo=None, hi=None, lo_open=False, allow_inf=False):
    def check(v):
        what = "a number"
        if lo is not None:
            what += " %s %g" % (">" if lo_open else ">=", lo)
        if hi is not None:
            what += (" and" if lo is not None else "") + " <= %g" % hi
        if not _is_num(v):
            raise _Bad("expected %s, got %s" % (what, _desc(v)))
        v = float(v)
        if math.isnan(v) or (math.isinf(v) and not allow_inf):
            raise _Bad("expected a finite number, got %r" % v)
        if lo is not None and (v <= lo if lo_open else v < lo):
            raise _Bad("expected %s, got %r" % (what, v))
        if hi is not None and v > hi:
            raise _Bad("expected %s, got %r" % (what, v))
        return v
    check.expected = "number"
    return check


def integer(lo=None, hi=None):
    def check(v):
        what = "an integer" + ("" if lo is None else " >= %d" % lo) + (
            "" if hi is None else " <= %d" % hi)
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
            raise _Bad("expected %s, got %s" % (what, _desc(v)))
        v = int(v)
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise _Bad("expected %s, got %d" % (what, v))
        return v
    check.expected = "integer"
    return check


def boolean(v):
    if not isinstance(v, (bool, np.bool_)):
        raise _Bad("expected true or false, got %s" % _desc(v))
    return bool(v)


boolean.expected = "boolean"


def string(choices=None):
    def check(v):
        if not isinstance(v, str):
            raise _Bad("expected a string, got %s" % _desc(v))
        if choices is not None and v not in choices:
            raise _Bad("expected one of %s, got %r" % (", ".join(repr(c) for c in choices), v))
        return v
    check.expected = "string"
    return check


def array(n, item):
    def check(v):
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if not isinstance(v, (list, tuple)) or len(v) != n:
            raise _Bad("expected an array of %d %ss, got %s" % (n, item.expected, _desc(v)))
        out = []
        for k, x in enumerate(v):
            try:
                out.append(item(x))
            except _Bad as e:
                raise _Bad("element %d: %s" % (k, e)) from None
        return out
    check.expected = "array"
    return check


vec3 = array(3, num())


def vec3_list(min_len=0):
    def check(v):
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if not isinstance(v, (list, tuple)) or len(v) < min_len:
            raise _Bad("expected an array of [x, y, z] points, got %s" % _desc(v))
        out = []
        for k, p in enumerate(v):
            try:
                out.append(vec3(p))
            except _Bad as e:
                raise _Bad("point %d: %s" % (k, e)) from None
        return out
    check.expected = "array"
    return check


def either(*checks, expected):
    def check(v):
        errors = []
        for c in checks:
            try:
                return c(v)
            except _Bad as e:
                errors.append(str(e))
        raise _Bad("expected %s, got %s" % (expected, _desc(v)))
    check.expected = expected
    return check


def num_or_list(lo=None):
    one = num(lo)

    def check(v):
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if isinstance(v, (list, tuple)):
            out = []
            for k, x in enumerate(v):
                try:
                    out.append(one(x))
                except _Bad as e:
                    raise _Bad("element %d: %s" % (k, e)) from None
            return out
        return one(v)
    check.expected = "number or array"
    return check


_REQ = object()


class Key:
    """One key of a table: its check, its default (_REQ: required) and its doc."""

    def __init__(self, check, default=None, doc=""):
        self.check, self.default, self.doc = check, default, doc

    @property
    def required(self):
        return self.default is _REQ


def _u32(doc, default=None):
    return Key(integer(0, 0xFFFFFFFF), default, doc)


_COMMON_SYSTEM = {
    "type": Key(string(), _REQ, "the system (see below)"),
    "weight": Key(num(), None, "multiplies the system's force (default 1)"),
    "group": _u32("the system acts on particles whose groups & group != 0 (default: all)"),
    "enabled": Key(boolean, None, "false: added but switched off (default true)"),
}

#: [world] keys
WORLD_KEYS = {
    "integrator": Key(string(), None, '"euler" | "symplectic_euler" | "verlet" (default) | '
                      '"rk4" | "gsl:rk2" | "gsl:rk4" | "gsl:rkf45" | "gsl:rkck" | "gsl:rk8pd"'),
    "dt": Key(num(0, None, lo_open=True), None, "step, s (default 1/60)"),
    "substeps": Key(integer(1, 1000000), None, "sub-steps per step (default 1)"),
    "steps": Key(integer(0, 10 ** 9), None, "steps a run takes (default 240)"),
    "seed": Key(integer(0, 2 ** 64 - 1), None, "the world's random stream (default 0)"),
    "capacity": Key(integer(1, 0x7FFFFFFF), None, "rows reserved at first (default 1024; grows)"),
    "guard": Key(boolean, None, "refuse a step that makes the state non-finite (default true)"),
    "rtol": Key(num(0), None, "adaptive GSL integrators: relative tolerance (default 0)"),
    "atol": Key(num(0), None, "adaptive GSL integrators: absolute tolerance (default 0)"),
}

_PIN_NAMES = ("top-left", "top-right", "bottom-left", "bottom-right", "top", "bottom", "left",
              "right")


def _pins(v):
    names = ", ".join(_PIN_NAMES)
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, (list, tuple)):
        raise _Bad("expected a pin name or an array of them (%s), got %s" % (names, _desc(v)))
    for x in v:
        if not isinstance(x, str) or x not in _PIN_NAMES:
            raise _Bad("expected pin names among %s, got %s" % (names, _desc(x)))
    return list(v)


_pins.expected = "array"
_three = either(num(0), array(3, num(0)),
                expected="a number >= 0 or 3 of them (structural, shear, bend)")


def _pinned_check(v):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (list, tuple)):
        return [integer(0)(x) for x in v]
    raise _Bad("expected true, false or an array of indices into the set, got %s" % _desc(v))


_pinned_check.expected = "boolean or array"

_SET_COMMON = {
    "kind": Key(string(), _REQ, '"list" | "random" | "grid" | "chain" | "cloth" | "fluid_block"'),
    "groups": _u32("group mask of the set's particles (default 1)"),
    "pinned": Key(_pinned_check, None, "true: pin every particle of the set; or an array of "
                  "indices into the set (default false)"),
}

#: [[particles]] keys, by kind (plus kind, groups, pinned for every kind)
PARTICLE_KEYS = {
    "list": {
        "pos": Key(vec3_list(), _REQ, "[[x, y, z], ...], m"),
        "vel": Key(either(vec3, vec3_list(), expected="[x, y, z] or one per particle"), None,
                   "velocity: one for all or one per particle, m/s (default 0)"),
        "mass": Key(num_or_list(0), None, "kg, > 0: one for all or one per particle (default 1)"),
    },
    "random": {
        "count": Key(integer(0, 10 ** 7), _REQ, "number of particles"),
        "shape": Key(string(("box", "sphere")), None, '"box" (default) or "sphere"'),
        "lo": Key(vec3, None, "box: lower corner, m (default [-1, -1, -1])"),
        "hi": Key(vec3, None, "box: upper corner, m (default [1, 1, 1])"),
        "center": Key(vec3, None, "sphere: centre, m (default [0, 0, 0])"),
        "radius": Key(num(0), None, "sphere: radius, m (default 1)"),
        "dim": Key(integer(2, 3), None, "2: every particle at z = the box's (or sphere's) "
                   "middle, velocities in the x-y plane (default 3)"),
        "seed": Key(integer(0, 2 ** 64 - 1), None, "numpy seed of this set (default: the "
                    "world's seed + 1000 * the set's index)"),
        "vel": Key(vec3, None, "mean velocity, m/s (default 0)"),
        "vel_spread": Key(num(0), None, "plus a uniform random vector in a ball of this "
                          "radius, m/s (default 0)"),
        "mass": Key(num(0, None, lo_open=True), None, "kg (default 1)"),
    },
    "grid": {
        "origin": Key(vec3, None, "the first particle, m (default [0, 0, 0])"),
        "counts": Key(array(3, integer(1, 10 ** 6)), _REQ, "[nx, ny, nz] particles per axis"),
        "spacing": Key(either(num(0, None, lo_open=True), array(3, num(0, None, lo_open=True)),
                              expected="a number > 0 or 3 of them"), _REQ, "m"),
        "vel": Key(vec3, None, "velocity of all, m/s (default 0)"),
        "mass": Key(num(0, None, lo_open=True), None, "kg (default 1)"),
    },
    "chain": {
        "n": Key(integer(2, 10 ** 6), _REQ, "particles from start to end"),
        "start": Key(vec3, _REQ, "m"),
        "end": Key(vec3, _REQ, "m"),
        "ks": Key(num(0), _REQ, "spring stiffness, N/m"),
        "kd": Key(num(0), None, "spring damping, kg/s (default 0)"),
        "mass": Key(num(0, None, lo_open=True), None, "kg per particle (default 1)"),
        "pin": Key(string(("none", "start", "end", "both")), None,
                   '"none" | "start" (default) | "end" | "both"'),
    },
    "cloth": {
        "nx": Key(integer(2, 46340), _REQ, "particles across"),
        "ny": Key(integer(2, 46340), _REQ, "particles down"),
        "spacing": Key(num(0, None, lo_open=True), _REQ, "m"),
        "origin": Key(vec3, None, "particle (0, 0), m (default [0, 0, 0])"),
        "u": Key(vec3, None, "direction of i (default [1, 0, 0])"),
        "v": Key(vec3, None, "direction of j (default [0, -1, 0]: hanging down)"),
        "ks": Key(_three, None, "stiffness: one for all or [structural, shear, bend], N/m "
                  "(default [500, 200, 50])"),
        "kd": Key(_three, None, "damping: one for all or 3, kg/s (default [0.05, 0.02, 0.01])"),
        "shear": Key(boolean, None, "shear springs (default true)"),
        "bend": Key(boolean, None, "bend springs (default true)"),
        "pin": Key(_pins, None, 'pinned corners or edges (default ["top-left", "top-right"]; '
                   '[] for none)'),
        "mass": Key(num(0, None, lo_open=True), None, "kg per particle (default 0.01)"),
    },
    "fluid_block": {
        "lo": Key(vec3, _REQ, "m"),
        "hi": Key(vec3, _REQ, "m"),
        "spacing": Key(num(0, None, lo_open=True), _REQ, "m"),
        "rest_density": Key(num(0, None, lo_open=True), _REQ, "kg/m^dim"),
        "dim": Key(integer(2, 3), None, "2 or 3 (default 3)"),
    },
}


def _script_entry(v):
    if not isinstance(v, dict):
        raise _Bad("expected an inline table {at = ..., grab/move/release = ...}, got %s"
                   % _desc(v))
    allowed = {"at", "grab", "radius", "move", "over", "release"}
    for k in v:
        if k not in allowed:
            raise _Bad("unknown key %r (expected %s)" % (k, ", ".join(sorted(allowed))))
    if "at" not in v:
        raise _Bad("missing 'at' (the time of the action, s)")
    acts = [k for k in ("grab", "move", "release") if k in v]
    if len(acts) != 1:
        raise _Bad("expected exactly one of grab, move, release")
    out = {"at": num(0)(v["at"])}
    if "grab" in v:
        out["grab"] = vec3(v["grab"])
        if "radius" in v:
            out["radius"] = num(0, None, lo_open=True)(v["radius"])
    elif "radius" in v:
        raise _Bad("'radius' goes with 'grab'")
    if "move" in v:
        out["move"] = vec3(v["move"])
        if "over" in v:
            out["over"] = num(0)(v["over"])
    elif "over" in v:
        raise _Bad("'over' goes with 'move'")
    if "release" in v:
        if v["release"] is not True:
            raise _Bad("release must be true")
        out["release"] = True
    return out


def _script(v):
    if not isinstance(v, (list, tuple)):
        raise _Bad("expected an array of inline tables, got %s" % _desc(v))
    out, last = [], -1.0
    for k, e in enumerate(v):
        try:
            e = _script_entry(e)
        except _Bad as exc:
            raise _Bad("action %d: %s" % (k, exc)) from None
        if e["at"] < last:
            raise _Bad("action %d: times must not decrease (%g after %g)" % (k, e["at"], last))
        last = e["at"]
        out.append(e)
    return out


_script.expected = "array"


def _pairs(v):
    if not isinstance(v, (list, tuple)):
        raise _Bad("expected an array of [i, j] particle indices, got %s" % _desc(v))
    return [array(2, integer(0))(p) for p in v]


_pairs.expected = "array"


#: the keys of each entry of a wind's field = [...], by field type (lp.fields)
_FIELD_KEYS = {
    "uniform": {"velocity": vec3},
    "vortex": {"center": vec3, "axis": vec3, "circulation": num(),
               "core_radius": num(0, None, lo_open=True)},
    "gust": {"velocity": vec3, "lo": vec3, "hi": vec3, "period": num(0), "duty": num(0, 1),
             "edge": num(0)},
    "turbulence": {"amplitude": num(0), "length_scale": num(0, None, lo_open=True),
                   "time_scale": num(0, None, lo_open=True, allow_inf=True),
                   "seed": integer(0, 0xFFFFFFFF)},
    "grid": {"file": string(), "lo": vec3, "hi": vec3},
}
_FIELD_REQUIRED = {"grid": ("file", "lo", "hi")}


def _field_entry(v):
    if not isinstance(v, dict):
        raise _Bad("expected an inline table {type = ..., ...}, got %s" % _desc(v))
    typ = v.get("type")
    if typ not in _FIELD_KEYS:
        raise _Bad("expected type = one of %s, got %s" % (
            ", ".join(repr(t) for t in _FIELD_KEYS), _desc(typ) if typ is not None else "none"))
    keys = _FIELD_KEYS[typ]
    out = {"type": typ}
    for k, x in v.items():
        if k == "type":
            continue
        if k not in keys:
            raise _Bad("%s field: unknown key %r (expected %s)" % (typ, k, ", ".join(sorted(keys))))
        try:
            out[k] = keys[k](x)
        except _Bad as exc:
            raise _Bad("%s field: %s: %s" % (typ, k, exc)) from None
    for k in _FIELD_REQUIRED.get(typ, ()):
        if k not in out:
            raise _Bad("%s field: missing %r" % (typ, k))
    return out


def _fields(v):
    if not isinstance(v, (list, tuple)) or not v:
        raise _Bad("expected a non-empty array of field tables, got %s" % _desc(v))
    out = []
    for k, e in enumerate(v):
        try:
            out.append(_field_entry(e))
        except _Bad as exc:
            raise _Bad("field %d: %s" % (k, exc)) from None
    return out


_fields.expected = "array"


def _opt_num(lo=None, lo_open=False):
    return num(lo, None, lo_open=lo_open)


#: [[systems]] keys by type (plus type, weight, group, enabled for every type)
SYSTEM_KEYS = {
    "gravity": {"g": Key(vec3, None, "m/s^2 (default [0, -9.81, 0])")},
    "drag": {"kd": Key(num(0), None, "kg/s (default 0.1)")},
    "wind": {"velocity": Key(vec3, None, "m/s (default [1, 0, 0]; with field: a uniform part "
                             "added to it)"),
             "k": Key(num(0), None, "kg/s (default 0.1)"),
             "field": Key(_fields, None, "the wind varies in space and time: an array of "
                          "{type = \"vortex\" | \"gust\" | \"turbulence\" | \"grid\" | \"uniform\", "
                          "...} summed (lp.fields; grid: file = an .npy (nx, ny, nz, 3) array, "
                          "relative to the scene file, lo, hi)")},
    "springs": {
        "pairs": Key(_pairs, _REQ, "[[i, j], ...]: indices of particles in the order the "
                     "[[particles]] sets made them"),
        "ks": Key(num_or_list(0), None, "N/m: one for all or one per spring (default 1)"),
        "kd": Key(num_or_list(0), None, "kg/s: one or one per spring (default 0)"),
        "rest": Key(num_or_list(0), None, "m: one or one per spring (default: the distance "
                    "when built)"),
    },
    "flock": {
        "k_coherence": Key(num(), None, "N/m (default 1)"),
        "k_separation": Key(num(), None, "(default 0)"),
        "k_alignment": Key(num(), None, "kg/s (default 1)"),
        "radius": Key(num(0, None, lo_open=True), None, "neighbour radius, m (default none: "
                      "then k_nearest is needed)"),
        "k_nearest": Key(integer(1, 64), None, "the k nearest neighbours (default: all within "
                         "radius)"),
        "alignment": Key(string(("match", "seed")), None, '"match" (default) or "seed"'),
        "separation": Key(string(("linear", "inverse")), None, '"linear" (default) or "inverse"'),
        "max_speed": Key(num(0, None, lo_open=True), None, "m/s (default none)"),
        "min_speed": Key(num(0), None, "m/s (default none)"),
        "noise": Key(num(0, 1), None, "Vicsek noise in [0, 1] (default 0)"),
        "dim": Key(integer(2, 3), None, "2: noise in the x-y plane (default 3)"),
    },
    "fluid": {
        "rest_density": Key(num(0, None, lo_open=True), _REQ, "kg/m^dim"),
        "smoothing_length": Key(num(0, None, lo_open=True), _REQ, "h, m"),
        "speed_of_sound": Key(num(0, None, lo_open=True), _REQ, "m/s"),
        "viscosity": Key(num(0), _REQ, "Monaghan's artificial-viscosity alpha"),
        "gamma": Key(num(0, None, lo_open=True), None, "(default 7)"),
        "dim": Key(integer(2, 3), None, "2 or 3 (default 3)"),
    },
    "mouse": {
        "ks": Key(num(0), None, "N/m (default 50)"),
        "kd": Key(num(0), None, "kg/s (default 2)"),
        "script": Key(_script, None, "timed actions: {at = s, grab = [x, y, z], radius = r}, "
                      "{at = s, move = [x, y, z], over = s}, {at = s, release = true}"),
    },
    "emitter": {
        "rate": Key(num(0, 1e9), None, "particles per second (default 10)"),
        "pos": Key(vec3, None, "m (default [0, 0, 0])"),
        "vel": Key(vec3, None, "mean velocity, m/s (default [0, 5, 0])"),
        "spread": Key(num(0), None, "random velocity ball radius, m/s (default 1)"),
        "lifetime": Key(num(0), None, "s, 0 = forever (default 2)"),
        "radius": Key(num(0), None, "random position ball radius, m (default 0)"),
        "mass": Key(num(0, None, lo_open=True), None, "kg (default 1)"),
        "groups": _u32("group mask of the particles it spawns (default 1)"),
        "max_alive": _u32("its particles alive at once, at most (default 0: no limit)"),
    },
}

_COLLIDER_COMMON = {
    "type": Key(string(("plane", "sphere", "box")), _REQ, '"plane" | "sphere" | "box"'),
    "restitution": Key(num(0, 1), None, "normal speed kept at an impact, [0, 1] (default 0.5)"),
    "friction": Key(num(0), None, "Coulomb coefficient (default 0)"),
    "group": _COMMON_SYSTEM["group"],
    "enabled": _COMMON_SYSTEM["enabled"],
}
#: [[colliders]] keys by type (plus type, restitution, friction, group, enabled)
COLLIDER_KEYS = {
    "plane": {"normal": Key(vec3, None, "toward the allowed side (default [0, 1, 0])"),
              "point": Key(vec3, None, "a point of the plane, m (default [0, 0, 0])")},
    "sphere": {"center": Key(vec3, None, "m (default [0, 0, 0])"),
               "radius": Key(num(0, None, lo_open=True), None, "m (default 1)"),
               "inside": Key(boolean, None, "keep particles inside (default false)")},
    "box": {"lo": Key(vec3, None, "m (default [-1, -1, -1])"),
            "hi": Key(vec3, None, "m (default [1, 1, 1])"),
            "inside": Key(boolean, None, "keep particles inside (default true)")},
}


def _camera(v):
    if not isinstance(v, dict):
        raise _Bad("expected an inline table {projection = ...}, got %s" % _desc(v))
    allowed = {"projection": string(("xy", "xz", "zy", "perspective")), "eye": vec3,
               "target": vec3, "up": vec3, "fov": num(0, 179, lo_open=True)}
    out = {}
    for k, x in v.items():
        if k not in allowed:
            raise _Bad("unknown key %r (expected %s)" % (k, ", ".join(allowed)))
        try:
            out[k] = allowed[k](x)
        except _Bad as e:
            raise _Bad("%s: %s" % (k, e)) from None
    if out.get("projection", "xy") == "perspective" and "eye" not in out:
        raise _Bad("a perspective camera needs eye = [x, y, z]")
    return out


_camera.expected = "table"


def _out_path(*exts):
    """An output file of a scene: a relative path under the run's output directory
    (Simulation.run's out_dir, the CLI's --out-dir; an absolute path or one with '..'
    could overwrite any file), with one of these extensions."""
    def check(v):
        v = string()(v)
        if not v.strip():
            raise _Bad("expected a file name, got an empty string")
        if os.path.isabs(v) or v.startswith(("~", "\\")) or ":" in v:
            raise _Bad("expected a path relative to the output directory, got %r (an explicit "
                       "--out names any path)" % v)
        if any(part == ".." for part in v.replace("\\", "/").split("/")):
            raise _Bad("expected a path inside the output directory, got %r" % v)
        if not v.lower().endswith(exts):
            raise _Bad("expected a %s file name, got %r" % (" or ".join(exts), v))
        return v
    check.expected = "string"
    return check

#: [output] keys
OUTPUT_KEYS = {
    "gif": Key(_out_path(".gif"), None, "animated GIF to write, relative to the output "
               "directory (the command line's --out wins)"),
    "png": Key(_out_path(".png"), None, "PNG of the last frame (default: the GIF's name with "
               ".png)"),
    "every": Key(integer(1, 10 ** 9), None, "a frame every n steps (default: about 60 frames)"),
    "size": Key(array(2, integer(16, 4096)), None, "[width, height] in pixels (default "
                "[480, 360])"),
    "fps": Key(integer(1, 100), None, "GIF frames per second (default: real time, at most 50)"),
    "camera": Key(_camera, None, '{projection = "xy" (default) | "xz" | "zy" | "perspective", '
                  'eye = [..], target = [..], up = [..], fov = degrees}'),
    "bounds": Key(array(4, num()), None, "[x0, y0, x1, y1]: the rectangle shown by an "
                  "orthographic camera (default: fitted to the particles)"),
    "color": Key(string(("speed", "group")), None, '"speed" (default) or "group"'),
    "vmax": Key(num(0, None, lo_open=True), None, "speed of the brightest colour (default: "
                "the 99th percentile)"),
    "radius": Key(integer(1, 20), None, "particle radius in pixels (default: from the spacing)"),
    "springs": Key(boolean, None, "draw springs (default true)"),
    "colliders": Key(boolean, None, "draw colliders (default true)"),
    "states": Key(_out_path(".npz", ".csv"), None, "states of every particle every "
                  "states_every steps: .npz or .csv"),
    "states_every": Key(integer(1, 10 ** 9), None, "(default 10)"),
    "energy": Key(_out_path(".png"), None, "PNG plot of kinetic, potential and total energy "
                  "over time"),
}

_TOP = ("title", "description", "world", "particles", "systems", "colliders", "output")


# ---- line numbers --------------------------------------------------------------------------

def _line_of(text, path):
    """The 1-based line of `path` (a tuple like ("systems", 2, "kd")) in a TOML text, or
    None: a small scanner of table headers and keys, enough for the files we write."""
    if not text or not path:
        return None
    lines = text.splitlines()
    counts = {}
    current = ()
    best = None
    top = path[0]
    want_table = (top,) if len(path) == 1 or not isinstance(path[1], int) else (top, path[1])
    for no, raw in enumerate(lines, 1):
        s = raw.split("#", 1)[0].strip() if '"' not in raw else raw.strip()
        if s.startswith("[["):
            name = s[2:s.find("]]")].strip()
            counts[name] = counts.get(name, -1) + 1
            current = (name, counts[name])
            if current == want_table and best is None:
                best = no
            continue
        if s.startswith("["):
            current = (s[1:s.find("]")].strip(),)
            if current == want_table and best is None:
                best = no
            continue
        if "=" in s:
            key = s.split("=", 1)[0].strip().strip('"')
            rest = path[len(want_table):]
            if current == want_table and rest and key == rest[0]:
                return no
            if not current and len(path) == 1 and key == top:
                return no
    return best


# ---- the scene -----------------------------------------------------------------------------

def bundled():
    """{name: path} of the scenes shipped in libparticle/scenes/."""
    out = {}
    if os.path.isdir(SCENES_DIR):
        for f in sorted(os.listdir(SCENES_DIR)):
            if f.endswith(".toml"):
                out[f[:-5]] = os.path.join(SCENES_DIR, f)
    return out


def find_scene(name):
    """The path of a scene: an existing file, else a bundled scene's name. Raises
    SceneError (one line) if neither."""
    if os.path.isfile(name):
        return name
    b = bundled()
    key = os.path.basename(name)[:-5] if name.endswith(".toml") else name
    if os.sep not in name and key in b:
        return b[key]
    raise SceneError(name, "", "no such scene file (bundled scenes: %s)" % ", ".join(b))


class Scene:
    """A simulation as data: world settings, particle sets, systems, colliders, output.

    ``Scene(title="", description="", world=None, particles=(), systems=(),
    colliders=(), output=None, source="<scene>")``: every table is checked now (the
    same checks as a file gets). :meth:`load` / :meth:`loads` read TOML, :meth:`dumps` /
    :meth:`save` write it, :meth:`build` makes the :class:`Simulation`."""

    def __init__(self, title="", description="", world=None, particles=(), systems=(),
                 colliders=(), output=None, source="<scene>", _text=None):
        self.source = source
        self._text = _text
        d = {"title": title, "description": description, "world": world or {},
             "particles": list(particles), "systems": list(systems),
             "colliders": list(colliders), "output": output or {}}
        self._data = self._check_all(d)

    # -- reading -------------------------------------------------------------------------
    @classmethod
    def load(cls, name):
        """A scene from a TOML file, or a bundled scene by name ("fountain")."""
        path = find_scene(name)
        try:
            with open(path, "rb") as f:
                raw = f.read()
        except OSError as e:
            raise SceneError(name, "", "cannot read: %s" % (e.strerror or e)) from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise SceneError(path, "", "not UTF-8 text") from None
        return cls.loads(text, source=path)

    @classmethod
    def loads(cls, text, source="<string>"):
        """A scene from TOML text."""
        try:
            d = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise SceneError(source, "", "not valid TOML: %s" % e) from None
        except RecursionError:  # tomllib recurses once per level of nesting
            raise SceneError(source, "", "not a usable scene: values nested too deeply") from None
        return cls.from_dict(d, source=source, _text=text)

    @classmethod
    def from_dict(cls, d, source="<scene>", _text=None):
        """A scene from a dict shaped like the TOML file."""
        if not isinstance(d, dict):
            raise SceneError(source, "", "expected a table at the top")
        for k in d:
            if k not in _TOP:
                raise SceneError(source, k, "unknown key (expected %s)" % ", ".join(_TOP),
                                 _line_of(_text, (k,)))
        for k in ("title", "description"):
            if k in d and not isinstance(d[k], str):
                raise SceneError(source, k, "expected a string, got %s" % _desc(d[k]),
                                 _line_of(_text, (k,)))
        for k in ("world", "output"):
            if k in d and not isinstance(d[k], dict):
                raise SceneError(source, k, "expected a table [%s], got %s" % (k, _desc(d[k])),
                                 _line_of(_text, (k,)))
        for k in ("particles", "systems", "colliders"):
            if k in d and (not isinstance(d[k], list) or
                           not all(isinstance(x, dict) for x in d[k])):
                raise SceneError(source, k, "expected tables [[%s]], got %s" % (k, _desc(d[k])),
                                 _line_of(_text, (k,)))
        return cls(title=d.get("title", ""), description=d.get("description", ""),
                   world=d.get("world"), particles=d.get("particles", ()),
                   systems=d.get("systems", ()), colliders=d.get("colliders", ()),
                   output=d.get("output"), source=source, _text=_text)

    # -- checks ---------------------------------------------------------------------------
    def _fail(self, path, reason):
        raise SceneError(self.source, _path_str(path), reason, _line_of(self._text, path))

    def _table(self, t, schema, path):
        if not isinstance(t, dict):
            self._fail(path, "expected a table, got %s" % _desc(t))
        out = {}
        for k, v in t.items():
            if k not in schema:
                self._fail(path + (k,), "unknown key (expected %s)" % ", ".join(schema))
            try:
                out[k] = schema[k].check(v)
            except _Bad as e:
                self._fail(path + (k,), str(e))
        for k, spec in schema.items():
            if spec.required and k not in out:
                self._fail(path, "missing key '%s' (%s)" % (k, spec.doc))
        return out

    def _check_all(self, d):
        out = {"title": d["title"], "description": d["description"]}
        if not isinstance(out["title"], str) or not isinstance(out["description"], str):
            self._fail(("title",), "title and description must be strings")
        out["world"] = self._check_world(d["world"])
        out["particles"] = [self._check_set(p, i) for i, p in enumerate(d["particles"])]
        total = sum(self._set_size(p) for p in out["particles"])
        self._fluid = any(p["kind"] == "fluid_block" for p in out["particles"])
        out["systems"] = [self._check_system(s, i, total) for i, s in enumerate(d["systems"])]
        out["colliders"] = [self._check_collider(c, i) for i, c in enumerate(d["colliders"])]
        out["output"] = self._table(d["output"], OUTPUT_KEYS, ("output",))
        return out

    def _check_world(self, t):
        w = self._table(t, WORLD_KEYS, ("world",))
        integ = w.get("integrator")
        if integ is not None:
            from .world import INTEGRATORS
            if integ not in INTEGRATORS and not (integ.startswith("gsl:") and len(integ) > 4):
                self._fail(("world", "integrator"), "expected one of %s or gsl:<stepper>, got %r"
                           % (", ".join(INTEGRATORS), integ))
        return w

    def _check_set(self, t, i):
        path = ("particles", i)
        if not isinstance(t, dict):
            self._fail(path, "expected a table, got %s" % _desc(t))
        kind = t.get("kind")
        if kind is None:
            self._fail(path, "missing key 'kind' (%s)" % _SET_COMMON["kind"].doc)
        if kind not in PARTICLE_KEYS:
            self._fail(path + ("kind",), "expected one of %s, got %s"
                       % (", ".join(repr(k) for k in PARTICLE_KEYS), _desc(kind)))
        schema = dict(_SET_COMMON)
        schema.update(PARTICLE_KEYS[kind])
        p = self._table(t, schema, path)
        if kind == "list":
            n = len(p["pos"])
            v = p.get("vel")
            if v is not None and v and isinstance(v[0], list) and len(v) != n:
                self._fail(path + ("vel",), "expected %d velocities (one per pos), got %d"
                           % (n, len(v)))
            m = p.get("mass")
            if isinstance(m, list) and len(m) != n:
                self._fail(path + ("mass",), "expected %d masses (one per pos), got %d" % (n, len(m)))
            if m is not None and not all(x > 0 for x in (m if isinstance(m, list) else [m])):
                self._fail(path + ("mass",), "masses must be > 0")
        if kind == "random" and p.get("shape", "box") == "box":
            lo, hi = p.get("lo", [-1.0] * 3), p.get("hi", [1.0] * 3)
            if not all(a <= b for a, b in zip(lo, hi)):
                self._fail(path + ("hi",), "expected hi >= lo on every axis, got lo %r hi %r"
                           % (lo, hi))
        if kind == "random":
            for k in ("lo", "hi") if p.get("shape", "box") == "sphere" else ("center", "radius"):
                if k in p:
                    self._fail(path + (k,), "this key is for shape = %r"
                               % ("box" if k in ("lo", "hi") else "sphere"))
        pinned = p.get("pinned")
        if isinstance(pinned, list):
            n = self._set_size(p)
            bad = [x for x in pinned if x >= n]
            if bad:
                self._fail(path + ("pinned",), "index %d is past the set's %d particles"
                           % (bad[0], n))
        return p

    @staticmethod
    def _set_size(p):
        kind = p["kind"]
        if kind == "list":
            return len(p["pos"])
        if kind == "random":
            return p["count"]
        if kind == "grid":
            c = p["counts"]
            return c[0] * c[1] * c[2]
        if kind == "chain":
            return p["n"]
        if kind == "cloth":
            return p["nx"] * p["ny"]
        return 0  # fluid_block: known once built

    def _check_system(self, t, i, total):
        path = ("systems", i)
        if not isinstance(t, dict):
            self._fail(path, "expected a table, got %s" % _desc(t))
        typ = t.get("type")
        if typ is None:
            self._fail(path, "missing key 'type' (one of %s)" % ", ".join(SYSTEM_KEYS))
        if typ not in SYSTEM_KEYS:
            hint = " (colliders go in [[colliders]])" if typ in COLLIDER_KEYS else ""
            self._fail(path + ("type",), "expected one of %s, got %s%s"
                       % (", ".join(repr(k) for k in SYSTEM_KEYS), _desc(typ), hint))
        schema = dict(_COMMON_SYSTEM)
        schema.update(SYSTEM_KEYS[typ])
        s = self._table(t, schema, path)
        if typ == "springs":
            m = len(s["pairs"])
            for k, (a, b) in enumerate(s["pairs"]):
                if a == b:
                    self._fail(path + ("pairs",), "spring %d joins particle %d to itself" % (k, a))
                if max(a, b) >= total and not self._fluid:
                    self._fail(path + ("pairs",), "spring %d: index %d is past the %d particles "
                               "of the sets" % (k, max(a, b), total))
            for k in ("ks", "kd", "rest"):
                if isinstance(s.get(k), list) and len(s[k]) != m:
                    self._fail(path + (k,), "expected one value or %d (one per spring), got %d"
                               % (m, len(s[k])))
        if typ == "flock" and "radius" not in s and "k_nearest" not in s:
            self._fail(path, "a flock needs radius, k_nearest or both")
        return s

    def _check_collider(self, t, i):
        path = ("colliders", i)
        if not isinstance(t, dict):
            self._fail(path, "expected a table, got %s" % _desc(t))
        typ = t.get("type")
        if typ is None:
            self._fail(path, "missing key 'type' (plane, sphere or box)")
        if typ not in COLLIDER_KEYS:
            self._fail(path + ("type",), "expected 'plane', 'sphere' or 'box', got %s" % _desc(typ))
        schema = dict(_COLLIDER_COMMON)
        schema.update(COLLIDER_KEYS[typ])
        c = self._table(t, schema, path)
        if typ == "box":
            lo, hi = c.get("lo", [-1.0] * 3), c.get("hi", [1.0] * 3)
            if not all(a < b for a, b in zip(lo, hi)):
                self._fail(path + ("hi",), "expected hi > lo on every axis, got lo %r hi %r"
                           % (lo, hi))
        if typ == "plane" and c.get("normal") == [0.0, 0.0, 0.0]:
            self._fail(path + ("normal",), "expected a non-zero normal")
        return c

    # -- building it from Python ----------------------------------------------------------
    def _recheck(self, mutate):
        """Applies mutate(d) to a full copy of the scene and checks it all again; the scene
        changes only if that passes."""
        import copy
        d = copy.deepcopy(self._data)
        mutate(d)
        self._data = self._check_all(d)
        return self

    def add_particles(self, kind, **keys):
        """Appends a particle set (see PARTICLE_KEYS). Returns the scene."""
        return self._recheck(lambda d: d["particles"].append(dict(kind=kind, **keys)))

    def add_system(self, type, **keys):  # noqa: A002 - the TOML key
        """Appends a system (see SYSTEM_KEYS). Returns the scene."""
        return self._recheck(lambda d: d["systems"].append(dict(type=type, **keys)))

    def add_collider(self, type, **keys):  # noqa: A002
        """Appends a collider (see COLLIDER_KEYS). Returns the scene."""
        return self._recheck(lambda d: d["colliders"].append(dict(type=type, **keys)))

    def set_world(self, **keys):
        """Sets [world] keys. Returns the scene."""
        return self._recheck(lambda d: d.setdefault("world", {}).update(keys))

    def set_output(self, **keys):
        """Sets [output] keys. Returns the scene."""
        return self._recheck(lambda d: d.setdefault("output", {}).update(keys))

    # -- access ------------------------------------------------------------------------
    def to_dict(self):
        """A deep copy of the scene as plain dicts and lists (what the TOML holds)."""
        import copy
        d = copy.deepcopy(self._data)
        for k in ("title", "description"):
            if not d[k]:
                del d[k]
        for k in ("world", "output"):
            if not d[k]:
                del d[k]
        for k in ("particles", "systems", "colliders"):
            if not d[k]:
                del d[k]
        return d

    @property
    def title(self):
        return self._data["title"]

    @property
    def description(self):
        return self._data["description"]

    @property
    def world(self):
        return dict(self._data["world"])

    @property
    def output(self):
        return dict(self._data["output"])

    @property
    def name(self):
        base = os.path.basename(self.source)
        return base[:-5] if base.endswith(".toml") else (self.title or "scene")

    def __eq__(self, other):
        return isinstance(other, Scene) and self.to_dict() == other.to_dict()

    def __repr__(self):
        d = self._data
        return "<Scene %r: %d particle sets, %d systems, %d colliders>" % (
            d["title"] or self.source, len(d["particles"]), len(d["systems"]), len(d["colliders"]))

    # -- writing ----------------------------------------------------------------------------
    def dumps(self):
        """The scene as TOML text (reads back to an equal scene)."""
        return dumps(self.to_dict())

    def save(self, path):
        """Writes the scene as TOML; returns the path."""
        text = self.dumps()
        d = os.path.dirname(os.path.abspath(path))
        os.makedirs(d, exist_ok=True)
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
        return path

    # -- building the world -----------------------------------------------------------------
    def budget(self):
        """(particles, rows) the scene asks for: the particles of every set (a fluid block's
        from its extent and spacing) and the rows its world reserves (the larger of that and
        [world] capacity), computed without allocating anything."""
        total = 0
        for p in self._data["particles"]:
            n = self._set_size(p)
            if p["kind"] == "fluid_block":
                dim = p.get("dim", 3)
                n = 1
                for a in range(dim):
                    c = (p["hi"][a] - p["lo"][a]) / p["spacing"]
                    n *= int(min(c, 1e18)) + 1 if c > 0 else 0
            total += n
        return total, max(total, self._data["world"].get("capacity", 0))

    def build(self, max_particles=None):
        """A :class:`Simulation`: the World with every particle set, system and collider.
        Errors (a feature missing from this build, a value a class refuses) are
        SceneError naming the key. The scene's particle budget is checked first, before
        anything is allocated: at most `max_particles` particles and rows (None:
        MAX_PARTICLES)."""
        limit = MAX_PARTICLES if max_particles is None else int(max_particles)
        total, rows = self.budget()
        if rows > limit:
            what = ("world", "capacity") if rows > total else ("particles",)
            self._fail(what, "the scene asks for %d %s (about %.3g GB), more than the limit of "
                       "%d (--max-particles raises it)" % (
                           rows, "rows" if rows > total else "particles",
                           rows * BYTES_PER_PARTICLE / 1e9, limit))
        return Simulation(self)


# ---- TOML writer -----------------------------------------------------------------------------

def _key(k):
    if k and all(c.isalnum() or c in "_-" for c in k):
        return k
    return _str(k)


def _str(s):
    out = ['"']
    for ch in s:
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append("\\u%04x" % ord(ch))
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _value(v, indent=""):
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        r = repr(v)
        return r if ("." in r or "e" in r or "n" in r) else r + ".0"
    if isinstance(v, str):
        return _str(v)
    if isinstance(v, dict):
        return "{ " + ", ".join("%s = %s" % (_key(k), _value(x)) for k, x in v.items()) + " }" \
            if v else "{}"
    if isinstance(v, (list, tuple, np.ndarray)):
        items = [_value(x, indent + "  ") for x in v]
        one = "[" + ", ".join(items) + "]"
        if len(one) <= 88 or not items:
            return one
        return "[\n" + "".join(indent + "  " + x + ",\n" for x in items) + indent + "]"
    raise TypeError("cannot write %s to TOML" % type(v).__name__)


def dumps(d):
    """TOML text of a scene dict: top-level strings, then [world], the arrays of tables
    [[particles]], [[systems]], [[colliders]], then [output]. Floats are written with
    repr (shortest round trip), so reading it back gives the same numbers."""
    out = []
    for k in ("title", "description"):
        if k in d:
            out.append("%s = %s\n" % (k, _value(d[k])))
    order = [k for k in ("world", "particles", "systems", "colliders", "output") if k in d]
    order += [k for k in d if k not in order and k not in ("title", "description")]
    for k in order:
        v = d[k]
        if isinstance(v, dict):
            out.append("\n[%s]\n" % _key(k))
            for kk, x in v.items():
                out.append("%s = %s\n" % (_key(kk), _value(x)))
        elif isinstance(v, list) and all(isinstance(x, dict) for x in v):
            for item in v:
                out.append("\n[[%s]]\n" % _key(k))
                for kk, x in item.items():
                    out.append("%s = %s\n" % (_key(kk), _value(x)))
        else:
            out.append("%s = %s\n" % (_key(k), _value(v)))
    return "".join(out).lstrip("\n")


# ---- running it -------------------------------------------------------------------------------

class _MouseScript:
    """The timed actions of a scripted mouse."""

    def __init__(self, mouse, actions):
        self.mouse, self.actions, self.next = mouse, list(actions), 0
        self.glide = None  # (t0, t1, p0, p1)
        self.grabbed = []  # ids (or None) of each grab, in order

    def apply(self, t):
        eps = 1e-9 * max(1.0, abs(t))
        while self.next < len(self.actions) and self.actions[self.next]["at"] <= t + eps:
            a = self.actions[self.next]
            self.next += 1
            if "grab" in a:
                self.glide = None
                self.grabbed.append(self.mouse.grab(a["grab"], a.get("radius")))
            elif "move" in a:
                over = a.get("over", 0.0)
                if over > 0:
                    p0 = self.mouse.pointer
                    self.glide = (a["at"], a["at"] + over, np.asarray(p0, float),
                                  np.asarray(a["move"], float))
                else:
                    self.glide = None
                    self.mouse.move(a["move"])
            else:
                self.glide = None
                self.mouse.release()
        if self.glide is not None:
            t0, t1, p0, p1 = self.glide
            f = min(1.0, max(0.0, (t - t0) / (t1 - t0)))
            self.mouse.move(tuple(float(x) for x in p0 + f * (p1 - p0)))
            if f >= 1.0:
                self.glide = None


class RunResult(dict):
    """What :meth:`Simulation.run` did (a dict): steps, particles (at the end), max_particles,
    particle_steps, wall (s), rate (particle-steps/s), energy0, energy, drift, hash,
    frames, files ({kind: path})."""

    def summary(self, name="scene"):
        lines = ["libparticle run %s: %d steps of %g s (%s), t = %.3f s"
                 % (name, self["steps"], self["dt"], self["integrator"], self["time"]),
                 "  particles: %d at the end (at most %d), %d particle-steps"
                 % (self["particles"], self["max_particles"], self["particle_steps"]),
                 "  wall:      %.2f s, %.3g particle-steps/s" % (self["wall"], self["rate"])]
        e0, e1 = self["energy0"], self["energy"]
        drift = self["drift"]
        lines.append("  energy:    %.6g J at the start, %.6g J at the end (kinetic %.6g, potential "
                     "%.6g), drift %s" % (e0, e1, self["kinetic"], self["potential"],
                                          "n/a" if drift is None else "%+.3g%%" % (100 * drift)))
        lines.append("  state:     hash 0x%016x" % self["hash"])
        for kind, path in self["files"].items():
            extra = " (%d frames, %dx%d)" % (self["frames"], *self["size"]) if kind == "gif" else ""
            lines.append("  wrote:     %s%s" % (os.path.abspath(path), extra))
        for msg in self.get("notes", []):
            lines.append("  note:      %s" % msg)
        return "\n".join(lines)


class Simulation:
    """A built scene: ``world`` (lp.World), ``systems`` and ``colliders`` (the Python
    system objects, in the scene's order), ``springs`` (every Springs system, builders'
    included), ``mice``, ``ids`` (the particle sets' ids, one array per set) and
    :meth:`step` / :meth:`run`."""

    def __init__(self, scene):
        import libparticle as lp

        self.scene = scene
        d = scene._data
        wd = d["world"]
        self.dt = wd.get("dt", 1.0 / 60.0)
        self.substeps = wd.get("substeps", 1)
        self.steps = wd.get("steps", 240)
        self.seed = wd.get("seed", 0)
        kw = dict(integrator=wd.get("integrator", "verlet"), substeps=self.substeps,
                  seed=self.seed, guard=wd.get("guard", True), rtol=wd.get("rtol"),
                  atol=wd.get("atol"))
        if "capacity" in wd:
            kw["capacity"] = wd["capacity"]
        self._lp = lp
        try:
            self.world = lp.World(**kw)
        except lp.UnsupportedError as e:
            scene._fail(("world", "integrator"), str(e))
        self.springs, self.systems, self.colliders, self.mice, self.ids = [], [], [], [], []
        self._scripts = []
        for i, p in enumerate(d["particles"]):
            self.ids.append(self._spawn(i, p))
        self.all_ids = (np.concatenate([a.reshape(-1) for a in self.ids]) if self.ids
                        else np.zeros(0, np.uint64))
        for i, s in enumerate(d["systems"]):
            self.systems.append(self._system(i, s))
        for i, c in enumerate(d["colliders"]):
            self.colliders.append(self._collider(i, c))

    # -- building ------------------------------------------------------------------------
    def _wrap(self, path, fn, *a, **kw):
        """Calls fn; a ValueError/TypeError/ParticleError becomes a SceneError at path
        (the key it names, when it names one of the table's keys)."""
        lp = self._lp
        try:
            return fn(*a, **kw)
        except (ValueError, TypeError, lp.ParticleError) as e:
            msg = str(e)
            first = msg.split(" ", 1)[0]
            table = self._table_at(path)
            if isinstance(table, dict) and first in table:
                path = path + (first,)
            self.scene._fail(path, msg)

    def _table_at(self, path):
        t = self.scene._data
        for p in path:
            t = t[p]
        return t

    def _spawn(self, i, p):
        lp, w = self._lp, self.world
        path = ("particles", i)
        kind = p["kind"]
        groups = p.get("groups", 1)
        if kind == "list":
            pos = np.array(p["pos"], dtype=float).reshape(-1, 3)
            vel = p.get("vel")
            if vel is not None:
                vel = np.broadcast_to(np.array(vel, dtype=float), pos.shape)
            ids = self._wrap(path, w.spawn, pos, vel=vel, mass=p.get("mass", 1.0), groups=groups)
        elif kind == "random":
            n = p["count"]
            seed = p.get("seed", (self.seed + 1000 * i) % 2 ** 64)
            rng = np.random.default_rng(seed)
            dim = p.get("dim", 3)
            if p.get("shape", "box") == "box":
                lo, hi = np.array(p.get("lo", [-1.0] * 3)), np.array(p.get("hi", [1.0] * 3))
                pos = lo + (hi - lo) * rng.random((n, 3))
                mid = (lo[2] + hi[2]) / 2
            else:
                c, r = np.array(p.get("center", [0.0] * 3)), p.get("radius", 1.0)
                pos = c + r * _ball(rng, n, dim)
                mid = c[2]
            if dim == 2:
                pos[:, 2] = mid
            vel = np.broadcast_to(np.array(p.get("vel", [0.0] * 3)), (n, 3)).copy()
            if p.get("vel_spread", 0.0) > 0:
                vel += p["vel_spread"] * _ball(rng, n, dim)
            if dim == 2:
                vel[:, 2] = 0.0
            ids = self._wrap(path, w.spawn, pos, vel=vel, mass=p.get("mass", 1.0), groups=groups)
        elif kind == "grid":
            o = np.array(p.get("origin", [0.0] * 3))
            sp = p["spacing"]
            sp = np.array(sp if isinstance(sp, list) else [sp] * 3)
            nx, ny, nz = p["counts"]
            k, j, ii = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
            pos = o + np.stack([ii.ravel(), j.ravel(), k.ravel()], 1) * sp
            vel = np.broadcast_to(np.array(p.get("vel", [0.0] * 3)), pos.shape)
            ids = self._wrap(path, w.spawn, pos, vel=vel, mass=p.get("mass", 1.0), groups=groups)
        elif kind == "chain":
            ids, s = self._wrap(path, lp.chain, w, p["n"], p["start"], p["end"], p["ks"],
                                p.get("kd", 0.0), mass=p.get("mass", 1.0))
            self.springs.append(s)
            pin = p.get("pin", "start")
            ends = {"none": [], "start": [ids[0]], "end": [ids[-1]], "both": [ids[0], ids[-1]]}
            if ends[pin]:
                w.pin(ends[pin])
            if groups != 1:
                w.set_groups(ids, groups)
        elif kind == "cloth":
            kw = {k: p[k] for k in ("origin", "u", "v", "ks", "kd", "shear", "bend", "mass")
                  if k in p}
            if "pin" in p:
                kw["pin"] = p["pin"] if p["pin"] else None
            ids, s = self._wrap(path, lp.cloth, w, p["nx"], p["ny"], p["spacing"], **kw)
            ids = ids.reshape(-1)
            self.springs.append(s)
            if groups != 1:
                w.set_groups(ids, groups)
        else:  # fluid_block
            fb = getattr(lp, "fluid_block", None)
            if fb is None:
                self.scene._fail(path + ("kind",), "fluid blocks need lp.fluid_block, which "
                                 "this build does not have yet (the fluid plugin)")
            ids = self._wrap(path, fb, w, p["lo"], p["hi"], p["spacing"], p["rest_density"],
                             dim=p.get("dim", 3))
            ids = np.asarray(ids).reshape(-1)
            if groups != 1:
                w.set_groups(ids, groups)
        pinned = p.get("pinned")
        if pinned is True:
            w.pin(ids)
        elif isinstance(pinned, list) and pinned:
            w.pin(np.asarray(ids).reshape(-1)[pinned])
        return np.asarray(ids)

    def _common(self, s, keys):
        return {k: s[k] for k in keys if k in s}

    def _system(self, i, s):
        lp, w = self._lp, self.world
        path = ("systems", i)
        typ = s["type"]
        kw = self._common(s, ("weight", "group", "enabled"))
        params = {k: v for k, v in s.items() if k not in ("type", "weight", "group", "enabled")}
        if typ == "springs":
            n = len(self.all_ids)
            pairs = np.array(params["pairs"], dtype=np.int64).reshape(-1, 2)
            if pairs.size and pairs.max() >= n:
                self.scene._fail(path + ("pairs",), "index %d is past the %d particles"
                                 % (pairs.max(), n))
            ids = self.all_ids[pairs] if pairs.size else np.zeros((0, 2), np.uint64)
            obj = self._wrap(path, lp.Springs, ids, ks=params.get("ks", 1.0),
                             kd=params.get("kd", 0.0), rest=params.get("rest"), **kw)
            self._wrap(path, w.add, obj)
            self.springs.append(obj)
            return obj
        if typ == "wind" and "field" in params:
            params["field"] = self._wind_field(path + ("field",), params["field"])
        if typ == "mouse":
            script = params.pop("script", [])
            obj = self._wrap(path, lp.Mouse, **params, **kw)
            self._wrap(path, w.add, obj)
            self.mice.append(obj)
            self._scripts.append(_MouseScript(obj, script))
            return obj
        cls = {"gravity": "Gravity", "drag": "Drag", "wind": "Wind", "flock": "Flock",
               "fluid": "Fluid", "emitter": "Emitter"}[typ]
        klass = getattr(lp, cls, None)
        if klass is None:
            self.scene._fail(path + ("type",), "system type %r needs lp.%s, which this build "
                             "does not have yet" % (typ, cls))
        obj = self._wrap(path, klass, **params, **kw)
        self._wrap(path, w.add, obj)
        return obj

    def _wind_field(self, path, entries):
        """The lp.fields field of a wind's field = [...] (a sum if more than one)."""
        fields = self._lp.fields
        out = []
        for k, e in enumerate(entries):
            e = dict(e)
            typ = e.pop("type")
            if typ == "grid":
                name = e.pop("file")
                base = self.scene.source
                d = os.path.dirname(os.path.abspath(base)) if os.path.isfile(base) else os.getcwd()
                fpath = name if os.path.isabs(name) else os.path.join(d, name)
                try:
                    values = np.load(fpath, allow_pickle=False)
                except (OSError, ValueError) as exc:
                    self.scene._fail(path + (k, "file"), "cannot read %r as .npy: %s" % (fpath, exc))
                e["values"] = values
            cls = {"uniform": fields.Uniform, "vortex": fields.Vortex, "gust": fields.Gust,
                   "turbulence": fields.Turbulence, "grid": fields.Grid}[typ]
            out.append(self._wrap(path + (k,), cls, **e))
        return out[0] if len(out) == 1 else fields.Sum(out)

    def _collider(self, i, c):
        lp = self._lp
        path = ("colliders", i)
        klass = {"plane": lp.Plane, "sphere": lp.Sphere, "box": lp.Box}[c["type"]]
        kw = {k: v for k, v in c.items() if k != "type"}
        obj = self._wrap(path, klass, **kw)
        self._wrap(path, self.world.add, obj)
        return obj

    # -- stepping ----------------------------------------------------------------------------
    def step(self):
        """One step of dt: the mouse scripts act at the step's start time, then the world
        steps."""
        t = self.world.time
        for s in self._scripts:
            s.apply(t)
        self.world.step(self.dt, self.substeps)

    def energy(self):
        w = self.world
        return w.kinetic_energy(), w.potential_energy()

    def recorder(self):
        """A render.Recorder set up from [output] (camera, colour, springs, colliders)."""
        from . import render
        o = self.scene._data["output"]
        cam = o.get("camera", {})
        camera = render.Camera(cam.get("projection", "xy"), eye=cam.get("eye"),
                               target=cam.get("target", (0.0, 0.0, 0.0)),
                               up=cam.get("up", (0.0, 1.0, 0.0)), fov=cam.get("fov", 45.0))
        return render.Recorder(camera=camera, color=o.get("color", "speed"),
                               springs=self.springs if o.get("springs", True) else (),
                               colliders=self.colliders if o.get("colliders", True) else (),
                               mice=self.mice)

    def run(self, steps=None, out=None, png=None, save=None, energy=None, every=None,
            size=None, progress=False, max_frames=None, out_dir=None):
        """Runs `steps` steps (None: [world] steps) and writes what [output] asks for;
        `out` (GIF), `png`, `save` (states .npz/.csv), `energy` (PNG), `every`, `size`
        override it (None: the scene's; False: none). `max_frames` caps the GIF's frames
        (by taking every k-th). The scene's own file names are relative to `out_dir`
        (None: the current directory) and cannot leave it; the arguments name any path.
        Returns a :class:`RunResult`."""
        from . import render
        o = self.scene._data["output"]
        steps = self.steps if steps is None else int(steps)
        if steps < 0:
            raise ValueError("steps must be >= 0")
        base = os.path.realpath(out_dir if out_dir is not None else os.getcwd())

        def inside(key, rel):  # a scene's file name, under base (symbolic links resolved)
            full = os.path.realpath(os.path.join(base, rel))
            if os.path.commonpath([base, full]) != base:
                raise SceneError(self.scene.source, "output." + key, "%r leaves the output "
                                 "directory %s" % (rel, base))
            return full

        def pick(arg, key):  # None: the scene's; False or "": none
            if arg is None:
                return inside(key, o[key]) if o.get(key) else None
            return arg or None
        gif = pick(out, "gif")
        png = pick(png, "png")
        if gif is not None and png is None:
            png = os.path.splitext(gif)[0] + ".png"
        save = pick(save, "states")
        energy_png = pick(energy, "energy")
        size = tuple(size) if size is not None else tuple(o.get("size", (480, 360)))
        if every is None:
            every = o.get("every", max(1, steps // 60))
        if max_frames is not None and steps // every > max_frames:
            every = -(-steps // max_frames)
        states_every = o.get("states_every", 10)
        if save is not None and not save.endswith((".npz", ".csv")):
            raise SceneError(self.scene.source, "output.states", "expected a .npz or .csv "
                             "file name, got %r" % save)
        w = self.world
        rec = self.recorder() if (gif or png) else None
        states = []
        k0, p0 = self.energy()
        times, kin, pot = [w.time], [k0], [p0]
        max_n, psteps = len(w), 0
        if save is not None:
            states.append(self._state(0))
        bar = None
        if progress:
            from tqdm.auto import tqdm
            bar = tqdm(total=steps, unit="step", desc=self.scene.name, leave=False)
        t_start = _time.perf_counter()
        try:
            for k in range(1, steps + 1):
                psteps += len(w)
                self.step()
                n = len(w)
                max_n = max(max_n, n)
                ke, pe = self.energy()
                times.append(w.time)
                kin.append(ke)
                pot.append(pe)
                if rec is not None and (k % every == 0 or k == steps):
                    rec.capture(w)
                if save is not None and (k % states_every == 0 or k == steps):
                    states.append(self._state(k))
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
        wall = _time.perf_counter() - t_start
        if rec is not None and not rec.frames:
            rec.capture(w)
        files = {}
        if rec is not None:
            fps = o.get("fps", max(1, min(50, int(round(1.0 / (self.dt * every))))))
            images = rec.images(size, o.get("bounds"), o.get("vmax"), o.get("radius"))
            if gif:
                files["gif"] = render.save_gif(images, gif, fps)
            if png:
                files["png"] = render.save_png(images[-1], png)
        if save is not None:
            files["states"] = self._write_states(save, states)
        if energy_png:
            files["energy"] = self._plot_energy(energy_png, times, kin, pot)
        e0, e1 = k0 + p0, kin[-1] + pot[-1]
        scale = max(abs(e0), 1e-12)
        notes = []
        for s in self._scripts:
            if any(g is None for g in s.grabbed):
                notes.append("a scripted mouse grab found no particle within its radius")
        return RunResult(steps=steps, dt=self.dt, integrator=w.integrator, time=w.time,
                         particles=len(w), max_particles=max_n, particle_steps=psteps,
                         wall=wall, rate=psteps / wall if wall > 0 else float("inf"),
                         energy0=e0, energy=e1, kinetic=kin[-1], potential=pot[-1],
                         drift=(e1 - e0) / scale if abs(e0) > 1e-12 else None,
                         hash=w.state_hash(), frames=len(rec.frames) if rec else 0, size=size,
                         files=files, notes=notes,
                         energy_series=(np.array(times), np.array(kin), np.array(pot)))

    def _state(self, k):
        w = self.world
        return (k, w.time, np.array(w.ids), np.array(w.pos, dtype=np.float64),
                np.array(w.vel, dtype=np.float64))

    @staticmethod
    def _write_states(path, states):
        d = os.path.dirname(os.path.abspath(path))
        os.makedirs(d, exist_ok=True)
        counts = np.array([len(s[2]) for s in states], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(counts)])
        ids = np.concatenate([s[2] for s in states]) if states else np.zeros(0, np.uint64)
        pos = np.concatenate([s[3] for s in states]) if states else np.zeros((0, 3))
        vel = np.concatenate([s[4] for s in states]) if states else np.zeros((0, 3))
        step = np.array([s[0] for s in states], dtype=np.int64)
        t = np.array([s[1] for s in states], dtype=np.float64)
        if path.endswith(".npz"):
            np.savez_compressed(path, step=step, time=t, count=counts, offsets=offsets,
                                ids=ids.astype(np.uint64), pos=pos, vel=vel)
        else:
            with open(path, "w", encoding="ascii") as f:
                f.write("step,time,id,x,y,z,vx,vy,vz\n")
                for (k, tt, i, x, v) in states:
                    for r in range(len(i)):
                        f.write("%d,%r,%d,%r,%r,%r,%r,%r,%r\n" % (
                            k, tt, int(i[r]), float(x[r, 0]), float(x[r, 1]), float(x[r, 2]),
                            float(v[r, 0]), float(v[r, 1]), float(v[r, 2])))
        return path

    def _plot_energy(self, path, times, kin, pot):
        from . import render
        render.plot_energy(times, kin, pot, path, title=self.scene.name)
        return path


def _ball(rng, n, dim):
    """n points uniform in the unit ball (dim 3) or disc (dim 2, z = 0)."""
    d = rng.normal(size=(n, 3))
    if dim == 2:
        d[:, 2] = 0.0
    norm = np.sqrt(np.einsum("ij,ij->i", d, d))
    norm[norm == 0] = 1.0
    r = rng.random(n) ** (1.0 / dim)
    return d / norm[:, None] * r[:, None]
