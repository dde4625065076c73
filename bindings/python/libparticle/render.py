"""Pictures of particle worlds with Pillow: cameras, colours, springs, colliders, GIFs,
PNGs and energy plots. Headless and deterministic: the same frames give byte-identical
files (a fixed palette, integer rasterisation, no dithering, no quantiser, no fonts in
the frames).

    rec = Recorder()                     # what the world holds: springs, colliders, mice
    w.run(300, 1 / 60, every=2, callback=rec)
    gif, png = rec.save("out.gif")       # animated GIF + a PNG of the last frame

    rec = Recorder(camera=Camera("perspective", eye=(3, 2, 4), target=(0, 1, 0)),
                   color="density", headings=True)

or one picture of a world now: ``draw(w).save("now.png")``; an energy plot:
``plot_energy(times, kinetic, potential, "energy.png")``.

What is drawn comes from the world's own systems unless given: every Springs system's
springs (cloth as its mesh), every collider (Plane, Sphere, Box) at its pose of each
frame, every Mouse's spring to what it holds with a cross at the pointer. Pinned
particles get a ring. Particles are discs: of the world's "radius" column (world units)
if it has one, else of ``radius`` pixels (None: chosen from the particles' spacing in
the picture), smaller with distance in a perspective view, and shaded darker with depth
(three levels) so that a 3D cloud reads as one. Where two discs overlap the nearer one
wins, then the higher colour index (a flat 2D picture does not depend on drawing
order). Colour: "speed" (default), "group" (one colour per lowest group bit), the name
of any (n,) per-particle array of the world ("density", "pressure", "mass", ...), a
callable ``f(world) -> (n,)`` or an (n,) array, on a fixed ramp with a colour bar.

Cameras: "xy" (front view, x right, y up, seen from +z), "xz" (top view from +y: x
right, -z up), "zy" (side view: z right, y up, seen from -x), all orthographic with the
world rectangle shown chosen from the particles (or given as ``bounds``), and
"perspective" (eye, target, up, vertical field of view in degrees). Without a camera a
flat scene is seen face-on along its thin axis, a 3D one from a perspective camera that
frames it. :meth:`Camera.unproject` maps a pixel back to a ray in the world (each image
carries the camera and bounds it was drawn with in ``im.info``).
"""
import math
import os

import numpy as np

__all__ = ["Recorder", "Camera", "Frame", "capture", "render_frames", "draw", "save_gif",
           "save_png", "plot_energy", "framing", "PALETTE", "BACKGROUND", "GROUP_COLOURS",
           "SPRING", "COLLIDER", "POINTER", "PINNED", "HEADING", "TEXT", "PARTICLE_LAST"]

BACKGROUND = (12, 13, 22)
# the value ramp: low (deep blue) -> cyan -> green -> yellow -> high (near white)
_RAMP = np.array([(40, 60, 170), (40, 170, 220), (120, 220, 140), (250, 215, 60),
                  (255, 250, 235)], dtype=float)
#: one colour per group bit (the particle's lowest set bit, modulo 16)
GROUP_COLOURS = [(90, 170, 255), (255, 150, 60), (120, 230, 120), (240, 90, 120),
                 (200, 140, 255), (250, 230, 90), (80, 220, 220), (255, 255, 255),
                 (160, 120, 80), (120, 140, 160), (255, 120, 220), (150, 255, 200),
                 (255, 200, 160), (100, 100, 255), (200, 255, 100), (180, 180, 180)]
_NLEVEL = 48                 # levels of the value ramp
_SHADES = (1.0, 0.72, 0.5)   # depth shading: nearest third, middle, farthest
_NSHADE = len(_SHADES)
_RAMP0 = 1                                  # ramp level l, shade s: _RAMP0 + l + _NLEVEL s
_GROUP0 = _RAMP0 + _NLEVEL * _NSHADE        # group bit g, shade s: _GROUP0 + g + 16 s
#: the last palette index of a particle colour (particles are 1 .. PARTICLE_LAST)
PARTICLE_LAST = _GROUP0 + 16 * _NSHADE - 1
_BAR0 = PARTICLE_LAST + 1                   # the colour bar: the ramp, unshaded
SPRING, COLLIDER, POINTER, PINNED, HEADING, TEXT = range(_BAR0 + _NLEVEL, _BAR0 + _NLEVEL + 6)
_SPECIAL_RGB = [(120, 135, 180), (120, 135, 120), (255, 80, 80), (250, 250, 250),
                (235, 235, 200), (200, 200, 210)]


def _ramp(k):
    t = np.linspace(0, len(_RAMP) - 1, k)
    i = np.minimum(t.astype(int), len(_RAMP) - 2)
    f = (t - i)[:, None]
    return _RAMP[i] * (1 - f) + _RAMP[i + 1] * f


def _shade(rgb, s):
    bg = np.asarray(BACKGROUND, float)
    return np.rint(bg + (np.asarray(rgb, float) - bg) * s)


def _palette():
    ramp = _ramp(_NLEVEL)
    rows = [np.array([BACKGROUND], float)]
    rows += [_shade(ramp, s) for s in _SHADES]
    rows += [_shade(GROUP_COLOURS, s) for s in _SHADES]
    rows += [np.rint(ramp), np.array(_SPECIAL_RGB, float)]
    p = np.vstack(rows)
    rest = np.tile(np.array([BACKGROUND], float), (256 - len(p), 1))
    return np.vstack([p, rest]).astype(np.uint8)


#: (256, 3) uint8: 0 background; particles 1..PARTICLE_LAST (the value ramp in three
#: depth shades, then the group colours in three shades); the colour bar; then SPRING,
#: COLLIDER, POINTER, PINNED, HEADING, TEXT
PALETTE = _palette()


# ---- cameras ------------------------------------------------------------------------

def _unit(v, name):
    v = np.asarray(v, dtype=np.float64)
    n = float(np.sqrt(v @ v))
    if not n > 0 or not math.isfinite(n):
        raise ValueError("%s must be a finite non-zero vector" % name)
    return v / n


class Camera:
    """Where the picture is taken from.

    ``Camera("xy")`` / ``"xz"`` / ``"zy"``: orthographic views (see the module doc).
    ``Camera("perspective", eye=(x, y, z), target=(0, 0, 0), up=(0, 1, 0), fov=45)``:
    a pinhole camera at `eye` looking at `target`, `fov` the vertical field of view in
    degrees. :meth:`project` maps (n, 3) points to image-plane coordinates (n, 2) (world
    units for the orthographic views; tan-scaled so that the picture's height is [-1, 1]
    for the perspective one), their nearness (larger is nearer) and whether they are in
    front of the camera; :meth:`unproject` maps pixels back to rays."""

    PROJECTIONS = ("xy", "xz", "zy", "perspective")

    def __init__(self, projection="xy", eye=None, target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0),
                 fov=45.0):
        if projection not in self.PROJECTIONS:
            raise ValueError("projection must be one of %s, got %r"
                             % (", ".join(self.PROJECTIONS), projection))
        self.projection = projection
        self.target = np.asarray(target, dtype=np.float64).reshape(3)
        self.up = np.asarray(up, dtype=np.float64).reshape(3)
        self.fov = float(fov)
        if projection == "perspective":
            if eye is None:
                raise ValueError("a perspective camera needs eye=(x, y, z)")
            if not 0 < self.fov < 180:
                raise ValueError("fov must be in (0, 180) degrees, got %r" % fov)
            self.eye = np.asarray(eye, dtype=np.float64).reshape(3)
            f = _unit(self.target - self.eye, "target - eye")
            r = np.cross(f, _unit(self.up, "up"))
            if not np.sqrt(r @ r) > 1e-9:
                raise ValueError("up must not be parallel to the viewing direction")
            r = r / np.sqrt(r @ r)
            self._basis = (r, np.cross(r, f), f)
            self._k = 1.0 / math.tan(math.radians(self.fov) / 2)
        else:
            self.eye = None if eye is None else np.asarray(eye, dtype=np.float64).reshape(3)

    @property
    def perspective(self):
        return self.projection == "perspective"

    # image-plane axes (u right, v up) and the viewing direction of the orthographic views
    _ORTHO = {"xy": ((1, 0, 0), (0, 1, 0), (0, 0, -1)),
              "xz": ((1, 0, 0), (0, 0, -1), (0, -1, 0)),
              "zy": ((0, 0, 1), (0, 1, 0), (1, 0, 0))}

    def project(self, p):
        """(uv (n, 2), nearness (n,), in_front (n,) bool) of points p (n, 3)."""
        p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
        if self.projection == "xy":
            return p[:, :2].copy(), p[:, 2].copy(), np.ones(len(p), bool)
        if self.projection == "xz":
            return np.stack([p[:, 0], -p[:, 2]], 1), p[:, 1].copy(), np.ones(len(p), bool)
        if self.projection == "zy":
            return np.stack([p[:, 2], p[:, 1]], 1), -p[:, 0], np.ones(len(p), bool)
        r, u, f = self._basis
        d = p - self.eye
        z = d @ f
        front = z > 1e-6
        zz = np.where(front, z, 1.0)
        uv = np.stack([(d @ r) * self._k / zz, (d @ u) * self._k / zz], 1)
        return uv, -z, front

    def unproject(self, px, py, size, bounds=None):
        """Rays through pixels: (origin (n, 3), direction (n, 3) unit) for pixel
        coordinates px, py (scalars or arrays; x right, y down, pixel centres at
        integers, as the pictures are drawn) of a picture of `size` (w, h) drawn with
        this camera and the image-plane `bounds` it was drawn with (``im.info["bounds"]``
        of an image from this module; perspective cameras ignore them). A perspective
        ray starts at the eye; an orthographic one at the point of the plane through
        `target` facing the camera, and the particles on either side of that plane lie
        on its line (t < 0 is in front of the plane)."""
        w, h = int(size[0]), int(size[1])
        px = np.atleast_1d(np.asarray(px, dtype=np.float64))
        py = np.atleast_1d(np.asarray(py, dtype=np.float64))
        if self.perspective:
            a = (w - 1) / (h - 1)
            bounds = (-a, -1.0, a, 1.0)
        elif bounds is None:
            raise ValueError("an orthographic camera needs the bounds the picture was drawn "
                             "with (im.info['bounds'])")
        x0, y0, s = _fit(bounds, (w, h))
        u = x0 + px * s
        v = y0 + ((h - 1) - py) * s
        if self.perspective:
            r, up, f = self._basis
            d = f[None, :] + (u / self._k)[:, None] * r + (v / self._k)[:, None] * up
            d /= np.sqrt(np.einsum("ij,ij->i", d, d))[:, None]
            return np.tile(self.eye, (len(d), 1)), d
        eu, ev, ef = (np.asarray(a, float) for a in self._ORTHO[self.projection])
        t = self.target
        o = (t - (t @ eu) * eu - (t @ ev) * ev)[None, :] + u[:, None] * eu + v[:, None] * ev
        return o, np.tile(ef, (len(o), 1))

    def view_dir(self, center):
        """Unit vector from the viewer toward `center`."""
        if not self.perspective:
            return np.asarray(self._ORTHO[self.projection][2], float)
        return _unit(np.asarray(center, float) - self.eye, "center - eye")

    def to_dict(self):
        d = {"projection": self.projection}
        if self.perspective:
            d.update(eye=[float(v) for v in self.eye], target=[float(v) for v in self.target],
                     up=[float(v) for v in self.up], fov=self.fov)
        return d

    def __repr__(self):
        return "Camera(%s)" % ", ".join("%s=%r" % kv for kv in self.to_dict().items())


def _robust_box(points):
    """(lo, hi) of the 0.5..99.5 percentiles of (n, 3) points, or None."""
    pts = [p for p in points if len(p)]
    if not pts:
        return None
    allp = np.concatenate(pts)
    allp = allp[np.isfinite(allp).all(1)]
    if not len(allp):
        return None
    return np.percentile(allp, 0.5, axis=0), np.percentile(allp, 99.5, axis=0)


def default_camera(frames, colliders=()):
    """The camera a picture of these frames gets when none is given: a flat scene (its
    particles' extent along one axis under 1/1000 of the largest) face-on along that axis ("xy", "xz" or
    "zy"), anything else from a perspective camera above and in front, 40 degrees,
    far enough that the box of the particles, the mouse pointers, the spheres and the
    boxes fits."""
    frames = [_as_frame(f) for f in frames]
    box = _robust_box([f.pos for f in frames])
    if box is not None:  # flat: by the particles alone
        span = box[1] - box[0]
        big = float(span.max())
        if not big > 0:
            return Camera("xy")
        thin = int(np.argmin(span))
        if span[thin] <= 1e-3 * big:
            return Camera(("zy", "xz", "xy")[thin])
    box = _robust_box([f.pos for f in frames] + [f.pointers[:, 0] for f in frames] +
                      [_solid_corners(c) for f in frames for c in _frame_colliders(f, colliders)])
    if box is None:
        return Camera("xy")
    lo, hi = box
    span = hi - lo
    c = (lo + hi) / 2
    radius = 0.5 * float(np.sqrt(span @ span))
    dist = 1.1 * radius / math.sin(math.radians(20))
    d = np.array([0.45, 0.5, 1.0]) / math.sqrt(0.45 ** 2 + 0.5 ** 2 + 1.0)
    return Camera("perspective", eye=c + dist * d, target=c, fov=40.0)


# ---- colliders (poses) and their outlines (3D polylines) ----------------------------------

class Pose:
    """A collider as it was when a frame was captured: kind ("Plane", "Sphere", "Box")
    and its shape parameters (normal, point / center, radius / lo, hi)."""

    __slots__ = ("kind", "normal", "point", "center", "radius", "lo", "hi")

    def __init__(self, kind, **shape):
        self.kind = kind
        for k in self.__slots__[1:]:
            v = shape.get(k)
            setattr(self, k, None if v is None else (float(v) if k == "radius" else
                                                     np.array(v, dtype=np.float64)))

    @classmethod
    def of(cls, c):
        if isinstance(c, Pose):
            return c
        kind = type(c).__name__
        if kind == "Plane":
            return cls(kind, normal=c.normal, point=c.point)
        if kind == "Sphere":
            return cls(kind, center=c.center, radius=c.radius)
        if kind == "Box":
            return cls(kind, lo=c.lo, hi=c.hi)
        raise TypeError("not a collider (Plane, Sphere or Box): %s" % kind)


_COLLIDER_KINDS = ("Plane", "Sphere", "Box")


def _solid_corners(pose):
    """Corners of the axis box around a sphere or a box, (8, 3) (planes: none)."""
    if pose.kind == "Sphere":
        lo, hi = pose.center - pose.radius, pose.center + pose.radius
    elif pose.kind == "Box":
        lo, hi = pose.lo, pose.hi
    else:
        return np.zeros((0, 3))
    return np.array([[(lo, hi)[(k >> i) & 1][i] for i in range(3)] for k in range(8)])


def _tangents(n):
    n = _unit(n, "normal")
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, a)
    t1 /= np.sqrt(t1 @ t1)
    return t1, np.cross(n, t1)


def _subdivide(a, b, k=24):
    s = np.linspace(0.0, 1.0, k + 1)[:, None]
    return a[None, :] * (1 - s) + b[None, :] * s


def collider_outlines(collider, camera, center, extent):
    """3D polylines (a list of (k, 3) arrays) that draw a collider (a system or a
    :class:`Pose`): a plane as a 9x9 grid patch of half-size `extent` around the point of
    the plane nearest `center`; a sphere as its outline seen from the camera; a box as
    its 12 edges."""
    c = Pose.of(collider)
    out = []
    if c.kind == "Plane":
        n = _unit(c.normal, "normal")
        q = np.asarray(center, float)
        q = q - ((q - c.point) @ n) * n
        t1, t2 = _tangents(n)
        for s in np.linspace(-1.0, 1.0, 9):
            out.append(_subdivide(q + extent * (s * t1 - t2), q + extent * (s * t1 + t2)))
            out.append(_subdivide(q + extent * (s * t2 - t1), q + extent * (s * t2 + t1)))
    elif c.kind == "Sphere":
        t1, t2 = _tangents(camera.view_dir(c.center))
        a = np.linspace(0.0, 2 * math.pi, 73)[:, None]
        out.append(c.center + c.radius * (np.cos(a) * t1 + np.sin(a) * t2))
    elif c.kind == "Box":
        corners = _solid_corners(c)
        for k in range(8):
            for i in range(3):
                if not (k >> i) & 1:
                    out.append(_subdivide(corners[k], corners[k | (1 << i)]))
    return out


# ---- frames ---------------------------------------------------------------------------

class Frame:
    """One captured picture, all copies: positions (n, 3), speeds (n,), group masks (n,),
    spring segments (m, 2, 3), mouse segments (k, 2, 3: pointer, held particle), time,
    the colour values (n,) (None: the speeds), pinned (n,) bool, radius (n,) in world
    units or None, velocities (n, 3) or None, collider poses (a list of :class:`Pose`,
    or None: not captured)."""

    __slots__ = ("pos", "speed", "groups", "springs", "pointers", "time", "values",
                 "pinned", "radius", "vel", "colliders")

    def __init__(self, pos, speed=None, groups=None, springs=None, pointers=None, time=0.0,
                 values=None, pinned=None, radius=None, vel=None, colliders=None):
        self.pos = np.asarray(pos, dtype=np.float64).reshape(-1, 3)
        n = len(self.pos)
        self.speed = (np.zeros(n) if speed is None
                      else np.asarray(speed, dtype=np.float64).reshape(n))
        self.groups = (np.ones(n, np.uint32) if groups is None
                       else np.asarray(groups, dtype=np.uint32).reshape(n))
        self.springs = np.zeros((0, 2, 3)) if springs is None else np.asarray(springs, float)
        self.pointers = np.zeros((0, 2, 3)) if pointers is None else np.asarray(pointers, float)
        self.time = float(time)
        self.values = None if values is None else np.asarray(values, np.float64).reshape(n)
        self.pinned = (np.zeros(n, bool) if pinned is None
                       else np.asarray(pinned, bool).reshape(n))
        self.radius = None if radius is None else np.asarray(radius, np.float64).reshape(n)
        self.vel = None if vel is None else np.asarray(vel, np.float64).reshape(n, 3)
        self.colliders = None if colliders is None else [Pose.of(c) for c in colliders]


def _as_frame(f):
    if isinstance(f, Frame):
        return f
    xy, speed = f  # the old (xy (n, 2), speed (n,)) pairs
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return Frame(np.hstack([xy, np.zeros((len(xy), 1))]), speed)


def _frame_colliders(f, colliders):
    return f.colliders if f.colliders is not None else [Pose.of(c) for c in colliders]


def _of_kind(world, names):
    return [s for s in world.systems if type(s).__name__ in names]


def world_systems(world):
    """(springs, colliders, mice): the world's Springs, Plane/Sphere/Box and Mouse
    systems, what a picture draws by default."""
    return (_of_kind(world, ("Springs",)), _of_kind(world, _COLLIDER_KINDS),
            _of_kind(world, ("Mouse",)))


def _spring_segments(world, springs, x):
    segs = []
    for s in springs:
        if s is None or s.world is not world or len(s) == 0:
            continue
        rows = world.rows(s.pairs.reshape(-1)).reshape(-1, 2)
        segs.append(np.stack([x[rows[:, 0]], x[rows[:, 1]]], 1))
    return np.concatenate(segs) if segs else np.zeros((0, 2, 3))


def _pointer_segments(world, mice, x):
    segs = []
    for m in mice:
        if m is None or m.world is not world or m.held is None:
            continue
        segs.append(np.stack([np.asarray(m.pointer, float), x[world.rows(m.held)]]))
    return np.array(segs).reshape(-1, 2, 3)


def _radius_column(world):
    """The world's "radius" column (world units) as a copy, or None if it has none."""
    from ._core import REAL, ffi, lib
    idx = ffi.new("int *")
    with world._lock:
        if lib.ps_world_find_column(world._w, b"radius", idx) != lib.PS_OK:
            return None
        n = len(world)
        if n == 0:
            return np.zeros(0)
        ptr = ffi.cast("ps_real *", lib.ps_world_column(world._w, idx[0]))
        return np.frombuffer(ffi.buffer(ptr, n * np.dtype(REAL).itemsize), REAL).astype(float)


def check_color(color):
    """Raises if `color` is not something pictures can be coloured by."""
    if isinstance(color, str) or callable(color):
        return color
    a = np.asarray(color)
    if a.ndim != 1 or not np.issubdtype(a.dtype, np.number):
        raise ValueError("color must be 'speed', 'group', the name of a per-particle array "
                         "of the world, a callable f(world) -> (n,) or an (n,) array")
    return a


def color_values(world, color, speed=None):
    """The (n,) values particles are coloured by (None for "group")."""
    n = len(world)
    if isinstance(color, str):
        if color == "group":
            return None
        if color == "speed":
            if speed is not None:
                return speed
            v = np.asarray(world.vel, dtype=np.float64)
            return np.sqrt(np.einsum("ij,ij->i", v, v))
        try:
            a = getattr(world, color)
        except AttributeError:
            raise ValueError("color %r: the world has no per-particle array of that name"
                             % color) from None
    else:
        a = color(world) if callable(color) else color
    a = np.asarray(a)
    if a.shape != (n,) or not np.issubdtype(a.dtype, np.number):
        raise ValueError("color %r: expected %d numbers, one per particle, got shape %s"
                         % (color if isinstance(color, str) else type(color).__name__, n,
                            a.shape))
    return a.astype(np.float64)


def capture(world, springs=None, mice=None, colliders=None, color="speed"):
    """A :class:`Frame` of the world now. springs (Springs systems whose springs are
    drawn), mice (Mouse systems: their spring to the held particle), colliders
    (Plane/Sphere/Box: their pose now): None takes the world's own; color: what the
    values are (see the module doc)."""
    dsp, dco, dmi = world_systems(world)
    springs = dsp if springs is None else springs
    mice = dmi if mice is None else mice
    colliders = dco if colliders is None else colliders
    pos = np.array(world.pos, dtype=np.float64)
    vel = np.array(world.vel, dtype=np.float64)
    speed = np.sqrt(np.einsum("ij,ij->i", vel, vel))
    return Frame(pos, speed, np.array(world.groups), _spring_segments(world, springs, pos),
                 _pointer_segments(world, mice, pos), world.time,
                 values=color_values(world, color, speed), pinned=world.pinned,
                 radius=_radius_column(world), vel=vel,
                 colliders=[Pose.of(c) for c in colliders])


# ---- rasterisation --------------------------------------------------------------------

def _bounds(points, margin=0.05, whole=()):
    """The rectangle of 99% of `points` (lists of (n, 2)) and all of `whole`, widened
    to a sensible shape and a margin."""
    pts = [p for p in points if len(p)]
    allp = np.concatenate(pts) if pts else np.zeros((0, 2))
    allp = allp[np.isfinite(allp).all(1)]
    every = [p for p in whole if len(p)]
    every = np.concatenate(every) if every else np.zeros((0, 2))
    every = every[np.isfinite(every).all(1)]
    if not len(allp) and not len(every):
        allp = np.zeros((1, 2))
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    if len(allp):
        lo, hi = np.percentile(allp, 0.5, axis=0), np.percentile(allp, 99.5, axis=0)
    if len(every):
        lo, hi = np.minimum(lo, every.min(0)), np.maximum(hi, every.max(0))
    span = hi - lo
    big = float(span.max())
    # a point or a line gets a sensible box: at least 1/20 of the other side, or 1 unit
    need = np.full(2, 1.0) if not big > 1e-12 else np.maximum(span, 0.05 * big)
    mid = (lo + hi) / 2
    lo, hi = mid - need / 2, mid + need / 2
    span = hi - lo
    lo, hi = lo - margin * span, hi + margin * span
    return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))


def _fit(bounds, size):
    """Widens bounds (x0, y0, x1, y1) to the image's aspect ratio (square pixels)."""
    x0, y0, x1, y1 = bounds
    w, h = size
    sx, sy = (x1 - x0) / (w - 1), (y1 - y0) / (h - 1)
    s = max(sx, sy)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return (cx - s * (w - 1) / 2, cy - s * (h - 1) / 2, s)


def _to_pixels(uv, view, h):
    x0, y0, s = view
    with np.errstate(over="ignore", invalid="ignore"):
        px = (uv[:, 0] - x0) / s
        py = (h - 1) - (uv[:, 1] - y0) / s
    return px, py


def framing(frames, size=(480, 360), camera=None, bounds=None, colliders=()):
    """(camera, bounds) a picture of these frames is drawn with: the given ones, else the
    default camera and the image-plane rectangle of 99% of the points with a margin
    (plus the mouse pointers, the spheres and the boxes); a perspective camera shows [-aspect, aspect] x [-1, 1]."""
    w, h = int(size[0]), int(size[1])
    frames = [_as_frame(f) for f in frames]
    camera = default_camera(frames, colliders) if camera is None else camera
    if camera.perspective:
        a = (w - 1) / (h - 1)
        return camera, (-a, -1.0, a, 1.0)
    if bounds is None:
        pts = [camera.project(f.pos)[0] for f in frames]
        whole = [camera.project(f.pointers[:, 0])[0] for f in frames if len(f.pointers)]
        for f in frames:
            for c in _frame_colliders(f, colliders):
                if c.kind in ("Sphere", "Box"):
                    for pl in collider_outlines(c, camera, (0, 0, 0), 1.0):
                        whole.append(camera.project(pl)[0])
        bounds = _bounds(pts, whole=whole)
    return camera, tuple(float(b) for b in bounds)


def _levels(values, lo, hi):
    t = (np.nan_to_num(values, nan=lo, posinf=hi, neginf=lo) - lo) / (hi - lo)
    return np.rint(np.clip(t, 0, 1) * (_NLEVEL - 1)).astype(np.int64)


def _colour_index(frame, color, vrange, shade):
    if color == "group":
        g = frame.groups.astype(np.uint64)
        low = g & (~g + np.uint64(1))                      # lowest set bit
        bit = np.where(low > 0, np.log2(np.maximum(low, 1).astype(np.float64)), 0)
        return _GROUP0 + (bit.astype(np.int64) % 16) + 16 * shade
    vals = frame.speed if frame.values is None else frame.values
    return _RAMP0 + _levels(vals, *vrange) + _NLEVEL * shade


def _value_range(frames, color, vmin, vmax):
    if color == "group":
        return (0.0, 1.0)
    vals = [(f.speed if f.values is None else f.values) for f in frames]
    vals = np.concatenate([v for v in vals if len(v)] or [np.zeros(1)])
    vals = vals[np.isfinite(vals)]
    if not len(vals):
        vals = np.zeros(1)
    if vmin is None:
        vmin = 0.0 if color == "speed" else float(np.percentile(vals, 1))
    if vmax is None:
        vmax = float(np.percentile(vals, 99))
    vmin, vmax = float(vmin), float(vmax)
    if not vmax > vmin:
        vmax = vmin + max(abs(vmin) * 1e-6, 1e-12) if vmax == vmin else vmin + 1.0
    return vmin, vmax


def _ok_pixels(px, py, front, size):
    w, h = size
    lim = 4 * (w + h)
    return front & np.isfinite(px) & np.isfinite(py) & (np.abs(px) < lim) & (np.abs(py) < lim)


def _lines(draw, polylines, camera, view, size, fill):
    """Draws 3D polylines, dropping pieces behind a perspective camera or far outside."""
    for pl in polylines:
        uv, _, front = camera.project(pl)
        px, py = _to_pixels(uv, view, size[1])
        ok = _ok_pixels(px, py, front, size)
        for i in range(len(pl) - 1):
            if ok[i] and ok[i + 1]:
                draw.line([(int(round(px[i])), int(round(py[i]))),
                           (int(round(px[i + 1])), int(round(py[i + 1])))], fill=fill)


def _segments(draw, segs, camera, view, size, fill):
    if len(segs) == 0:
        return
    uv, _, front = camera.project(segs.reshape(-1, 3))
    px, py = _to_pixels(uv, view, size[1])
    ok = _ok_pixels(px, py, front, size)
    px, py, ok = px.reshape(-1, 2), py.reshape(-1, 2), ok.reshape(-1, 2).all(1)
    ix, iy = np.rint(px).astype(np.int64), np.rint(py).astype(np.int64)
    for k in np.nonzero(ok)[0]:
        draw.line([(int(ix[k, 0]), int(iy[k, 0])), (int(ix[k, 1]), int(iy[k, 1]))], fill=fill)


_RMAX = 16  # the largest disc, pixels


def _auto_radius(frames, camera, view, size):
    """Pixels of a particle disc chosen from the spacing of the last frame's particles in
    the picture: 0.3 of the median nearest-neighbour distance, in [2, 5]."""
    f = frames[-1] if frames else None
    if f is None or len(f.pos) < 2:
        return 4
    uv, _, front = camera.project(f.pos)
    px, py = _to_pixels(uv, view, size[1])
    p = np.stack([px, py], 1)[_ok_pixels(px, py, front, size)]
    if len(p) < 2:
        return 4
    sample = p[np.linspace(0, len(p) - 1, min(len(p), 256)).astype(np.int64)]
    d2 = ((sample[:, None, :] - p[None, :, :]) ** 2).sum(-1)
    d2[d2 == 0] = np.inf
    nn = np.sqrt(d2.min(1))
    nn = nn[np.isfinite(nn)]
    if not len(nn):
        return 4
    return int(np.clip(np.rint(0.3 * np.median(nn)), 2, 5))


def _disc_radii(frame, camera, view, near, depth_ref, radius):
    """Pixel radius of each particle's disc (float, clipped to [1, _RMAX])."""
    s = view[2]
    n = len(frame.pos)
    if frame.radius is not None:
        if camera.perspective:
            r = frame.radius * camera._k / np.maximum(-near, 1e-9) / s
        else:
            r = frame.radius / s
    elif camera.perspective and depth_ref is not None:
        r = radius * depth_ref / np.maximum(-near, 1e-9)
    else:
        r = np.full(n, float(radius))
    return np.clip(np.nan_to_num(r, nan=1.0), 1.0, _RMAX)


def _particles(img, frame, camera, view, size, idx, rad):
    w, h = size
    n = len(frame.pos)
    if n == 0:
        return img, None, None, None
    uv, near, front = camera.project(frame.pos)
    px, py = _to_pixels(uv, view, h)
    ok = front & np.isfinite(px) & np.isfinite(py) & (np.abs(px) < 4 * w) & (np.abs(py) < 4 * h)
    px = np.rint(np.where(ok, px, -10 * w)).astype(np.int64)
    py = np.rint(np.where(ok, py, -10 * h)).astype(np.int64)
    # priority: nearer first, then the higher colour index; unique per particle order
    order = np.lexsort((idx, np.round(near, 9)))
    rank = np.empty(n, dtype=np.int64)
    rank[order] = np.arange(n, dtype=np.int64)
    prio = rank * 256 + idx
    buf = np.full((h, w), -1, dtype=np.int64)
    r2 = rad * rad
    rmax = int(math.ceil(rad.max()))
    for dy in range(-rmax + 1, rmax):
        for dx in range(-rmax + 1, rmax):
            inside = ok & (dx * dx + dy * dy < r2)
            if not inside.any():
                continue
            qx, qy = px + dx, py + dy
            m = inside & (qx >= 0) & (qx < w) & (qy >= 0) & (qy < h)
            np.maximum.at(buf, (qy[m], qx[m]), prio[m])
    hit = buf >= 0
    img[hit] = (buf[hit] & 255).astype(np.uint8)
    return img, px, py, ok


def _shades(near, nrange):
    lo, hi = nrange
    if not hi - lo > 1e-9 * max(1.0, abs(hi), abs(lo)):
        return np.zeros(len(near), np.int64)
    t = (hi - near) / (hi - lo)
    return np.clip((t * _NSHADE).astype(np.int64), 0, _NSHADE - 1)


def _colorbar(a, vrange, label):
    """A vertical bar of the ramp at the right edge with its range and label."""
    h, w = a.shape
    x1, y0, y1 = w - 8, 16, h - 16
    if y1 - y0 < 24:
        return
    rows = np.arange(y0, y1)
    lev = np.rint((y1 - 1 - rows) / (y1 - 1 - y0) * (_NLEVEL - 1)).astype(np.int64)
    a[y0:y1, x1 - 6:x1] = (_BAR0 + lev)[:, None]
    hi, lo = "%.3g" % vrange[1], "%.3g" % vrange[0]
    _text(a, x1 - 4 * len(hi), y0 - 7, hi, TEXT, 1)
    _text(a, x1 - 4 * len(lo), y1 + 2, lo, TEXT, 1)
    if label:
        _text(a, x1 - 10 - 4 * len(label), (y0 + y1) // 2 - 2, label, TEXT, 1)


def render_frames(frames, size=(480, 360), bounds=None, vmax=None, radius=None, camera=None,
                  color="speed", colliders=(), draw_springs=True, vmin=None, colorbar=None,
                  headings=False):
    """Pillow "P" images of `frames` (:class:`Frame` objects, or the older
    (xy (n, 2), speed (n,)) pairs). Each image's ``info["camera"]`` and
    ``info["bounds"]`` are what it was drawn with (for :meth:`Camera.unproject`).

    bounds (x0, y0, x1, y1): the image-plane rectangle shown (None: see :func:`framing`);
    camera None: :func:`default_camera`; color: "group", or the name of what the frames'
    values are ("speed" by default: the frames' values, else their speeds) for the colour
    bar's label; vmin, vmax: the values of the ends of the ramp (None: the 1st and 99th
    percentiles, 0 for the lower end of speed); radius: disc radius in pixels (None:
    chosen from the spacing; a world radius column wins); colliders: drawn in frames
    that captured none; colorbar None: shown unless colouring by group or narrower than
    240 pixels; headings: a short line along each particle's velocity."""
    from PIL import Image, ImageDraw

    w, h = int(size[0]), int(size[1])
    if w < 2 or h < 2:
        raise ValueError("size must be at least 2x2 pixels")
    if not isinstance(color, str):
        color = "value"
    if radius is not None:
        if isinstance(radius, bool) or not isinstance(radius, (int, np.integer)) or radius < 1:
            raise ValueError("radius must be an integer >= 1 pixel or None, got %r" % (radius,))
        radius = int(radius)
    frames = [_as_frame(f) for f in frames]
    camera, bounds = framing(frames, (w, h), camera, bounds, colliders)
    view = _fit(bounds, (w, h))
    vrange = _value_range(frames, color, vmin, vmax)
    if colorbar is None:
        colorbar = color != "group" and w >= 240 and h >= 120
    near_all = [camera.project(f.pos)[1][camera.project(f.pos)[2]] for f in frames]
    near_all = np.concatenate([v for v in near_all if len(v)] or [np.zeros(1)])
    near_all = near_all[np.isfinite(near_all)]
    if not len(near_all):
        near_all = np.zeros(1)
    nrange = (float(np.percentile(near_all, 2)), float(np.percentile(near_all, 98)))
    depth_ref = -float(np.median(near_all)) if camera.perspective else None
    if depth_ref is not None and not depth_ref > 0:
        depth_ref = None
    if radius is None:
        radius = _auto_radius(frames, camera, view, (w, h))
    # plane patches are centred in the picture
    if camera.perspective:
        center, extent = camera.target, 1.5 * float(np.sqrt((camera.target - camera.eye) @
                                                          (camera.target - camera.eye)))
    else:
        x0, y0, s = view
        cu, cv = x0 + s * (w - 1) / 2, y0 + s * (h - 1) / 2
        extent = 0.75 * s * max(w, h)
        center = {"xy": (cu, cv, 0.0), "xz": (cu, 0.0, -cv), "zy": (0.0, cv, cu)}[camera.projection]
    flat = PALETTE.reshape(-1).tolist()
    cache = {}
    out = []
    for f in frames:
        poses = _frame_colliders(f, colliders)
        key = tuple((c.kind,) + tuple(np.concatenate([np.ravel(getattr(c, k)) for k in
                                                      Pose.__slots__[1:]
                                                      if getattr(c, k) is not None]).tolist())
                    for c in poses)
        if key not in cache:
            base = Image.new("P", (w, h), 0)
            outlines = []
            for c in poses:
                outlines.extend(collider_outlines(c, camera, center, extent))
            if outlines:
                _lines(ImageDraw.Draw(base), outlines, camera, view, (w, h), COLLIDER)
            cache = {key: base}  # consecutive frames share their colliders' picture
        im = cache[key].copy()
        d = ImageDraw.Draw(im)
        if draw_springs:
            _segments(d, f.springs, camera, view, (w, h), SPRING)
        _segments(d, f.pointers, camera, view, (w, h), POINTER)
        a = np.array(im, dtype=np.uint8)
        near = camera.project(f.pos)[1]
        idx = _colour_index(f, color, vrange, _shades(near, nrange))
        rad = _disc_radii(f, camera, view, near, depth_ref, radius)
        a, px, py, ok = _particles(a, f, camera, view, (w, h), idx, rad)
        if colorbar:
            _colorbar(a, vrange, color if color not in ("value",) else "")
        im = Image.fromarray(a)  # "L"; putpalette makes it "P"
        d = ImageDraw.Draw(im)
        if px is not None:
            for k in np.nonzero(ok & f.pinned)[0]:
                r = int(math.ceil(rad[k])) + 1
                d.ellipse([px[k] - r, py[k] - r, px[k] + r, py[k] + r], outline=PINNED)
            if headings and f.vel is not None:
                _headings(d, f, camera, view, (w, h), px, py, ok, rad)
        if len(f.pointers):
            uv, _, front = camera.project(f.pointers[:, 0])
            qx, qy = _to_pixels(uv, view, h)
            for k in np.nonzero(_ok_pixels(qx, qy, front, (w, h)))[0]:
                x, y = int(round(qx[k])), int(round(qy[k]))
                d.line([(x - 3, y), (x + 3, y)], fill=POINTER)
                d.line([(x, y - 3), (x, y + 3)], fill=POINTER)
        im.putpalette(flat)
        im.info["camera"], im.info["bounds"] = camera, bounds
        out.append(im)
    return out


def _headings(d, f, camera, view, size, px, py, ok, rad):
    """A line from each moving particle's centre along its velocity, 2.5 radii long."""
    v = f.vel
    sp = np.sqrt(np.einsum("ij,ij->i", v, v))
    moving = ok & (sp > 0) & np.isfinite(sp)
    if not moving.any():
        return
    eps = 1e-3 * view[2] * max(size)
    ahead = f.pos + eps * v / np.where(sp > 0, sp, 1)[:, None]
    uv, _, front = camera.project(ahead)
    qx, qy = _to_pixels(uv, view, size[1])
    dx, dy = qx - px, qy - py
    dl = np.sqrt(dx * dx + dy * dy)
    good = moving & front & np.isfinite(dl) & (dl > 1e-9)
    for k in np.nonzero(good)[0]:
        L = 2.5 * rad[k] / dl[k]
        d.line([(int(px[k]), int(py[k])),
                (int(round(px[k] + dx[k] * L)), int(round(py[k] + dy[k] * L)))], fill=HEADING)


def save_gif(images, path, fps=30):
    """Writes an animated GIF (looping) of Pillow images."""
    if not images:
        raise ValueError("no frames to write")
    _mkdir(path)
    images[0].save(path, save_all=True, append_images=list(images[1:]), loop=0,
                   duration=max(1, int(round(1000 / fps))), optimize=False)
    return path


def save_png(image, path):
    """Writes one image as an RGB PNG."""
    _mkdir(path)
    image.convert("RGB").save(path)
    return path


def _mkdir(path):
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)


def draw(world, size=(480, 360), bounds=None, vmax=None, radius=None, camera=None,
         color="speed", springs=None, colliders=None, mice=None, vmin=None, colorbar=None,
         headings=False):
    """One Pillow image of the world now (springs, colliders, mice None: the world's)."""
    check_color(color)
    return render_frames([capture(world, springs, mice, colliders, color)], size, bounds,
                         vmax, radius, camera, color, vmin=vmin, colorbar=colorbar,
                         headings=headings)[0]


class Recorder:
    """Collects frames (copies); use as ``World.run`` callback, or call :meth:`capture`.

    camera (None: :func:`default_camera` of the frames), color (see the module doc),
    springs, colliders, mice (None: the world's own; () draws none), radius, vmin, vmax,
    colorbar, headings are used by :meth:`images` and :meth:`save`."""

    def __init__(self, camera=None, color="speed", springs=None, colliders=None, mice=None,
                 radius=None, vmin=None, vmax=None, colorbar=None, headings=False):
        self.frames = []
        self.camera = camera
        self.color = check_color(color)
        self.springs = None if springs is None else list(springs)
        self.colliders = None if colliders is None else list(colliders)
        self.mice = None if mice is None else list(mice)
        self.radius, self.vmin, self.vmax = radius, vmin, vmax
        self.colorbar, self.headings = colorbar, headings

    def __call__(self, world, step=None):
        self.capture(world)

    def capture(self, world):
        self.frames.append(capture(world, self.springs, self.mice, self.colliders, self.color))

    def images(self, size=(480, 360), bounds=None, vmax=None, radius=None):
        return render_frames(self.frames, size, bounds,
                             self.vmax if vmax is None else vmax,
                             self.radius if radius is None else radius, self.camera,
                             self.color, vmin=self.vmin, colorbar=self.colorbar,
                             headings=self.headings)

    def save(self, gif_path, png_path=None, size=(480, 360), fps=30, bounds=None, vmax=None,
             radius=None):
        """Writes the GIF and a PNG of the last frame (png_path None: gif_path with .png).
        Returns (gif_path, png_path)."""
        images = self.images(size, bounds, vmax, radius)
        if png_path is None:
            png_path = os.path.splitext(gif_path)[0] + ".png"
        save_gif(images, gif_path, fps)
        save_png(images[-1], png_path)
        return gif_path, png_path


# ---- energy over time -------------------------------------------------------------------

_FONT = {  # 3x5 bitmap digits and a few letters: labels without any font file
    "0": "111101101101111", "1": "010110010010111", "2": "111001111100111",
    "3": "111001111001111", "4": "101101111001001", "5": "111100111001111",
    "6": "111100111101111", "7": "111001001001001", "8": "111101111101111",
    "9": "111101111001111", "-": "000000111000000", ".": "000000000000010",
    "e": "000111111100111", "+": "000010111010000", "J": "001001001101111",
    "s": "000011110001110", "t": "010111010010011", "K": "101110100110101",
    "P": "110101110100100", "E": "111100111100111", " ": "000000000000000",
    "=": "000111000111000", "k": "100101110101101", "i": "010000010010010",
    "n": "000110101101101", "c": "000111100100111", "p": "000110101110100",
    "o": "000111101101111", "a": "000011101101111", "l": "010010010010011",
    "r": "000110101100100", "u": "000101101101111", "x": "000101010101000",
    "y": "000101111001110", "m": "000110111101101", "g": "011101111001110",
    "h": "100110101101101", "d": "001011101101011", "f": "011010111010010",
    "b": "100110101101110", "v": "000101101101010", "w": "000101101111111",
    "z": "000111011110111", "q": "000111101111001", "j": "001000001101111",
    ":": "000010000010000", "(": "010100100100010", ")": "010001001001010",
    "/": "001001010100100", ",": "000000000010100", "%": "101001010100101",
}


def _text(a, x, y, s, rgb, scale=2):
    """Draws s (lower-case letters, digits, a few signs) into the RGB array a at (x, y)."""
    for ch in s:
        bits = _FONT.get(ch, _FONT.get(ch.lower(), _FONT[" "]))
        for k, b in enumerate(bits):
            if b == "1":
                yy, xx = y + (k // 3) * scale, x + (k % 3) * scale
                a[yy:yy + scale, xx:xx + scale] = rgb
        x += 4 * scale
    return x


def _fmt(v):
    return "%.4g" % v


def plot_energy(t, kinetic, potential, path=None, size=(480, 300), title="energy"):
    """An RGB Pillow image (written to `path` as PNG if given) of kinetic, potential and
    total energy against time: three lines on a dark background, with the axes' ranges
    written in a built-in bitmap font (deterministic, no font files)."""
    from PIL import Image, ImageDraw

    t = np.asarray(t, float)
    k = np.asarray(kinetic, float)
    p = np.asarray(potential, float)
    if not (t.shape == k.shape == p.shape) or t.ndim != 1 or len(t) < 1:
        raise ValueError("t, kinetic and potential must be 1-D arrays of the same length >= 1")
    w, h = int(size[0]), int(size[1])
    if w < 120 or h < 80:
        raise ValueError("size must be at least 120x80 pixels")
    tot = k + p
    series = [(k, (90, 170, 255), "kinetic"), (p, (255, 150, 60), "potential"),
              (tot, (240, 240, 240), "total")]
    finite = np.concatenate([s[np.isfinite(s)] for s, _, _ in series]) if len(t) else np.zeros(1)
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if not hi > lo:
        lo, hi = lo - 1.0, hi + 1.0
    t0, t1 = float(t[0]), float(t[-1])
    if not t1 > t0:
        t1 = t0 + 1.0
    L, R, T, B = 56, 12, 26, 24
    a = np.zeros((h, w, 3), dtype=np.uint8)
    a[:] = BACKGROUND
    im = Image.fromarray(a)
    d = ImageDraw.Draw(im)
    d.rectangle([L, T, w - R, h - B], outline=(90, 95, 110))
    if lo < 0 < hi:  # the zero line
        y0 = int(round(T + (hi - 0.0) / (hi - lo) * (h - B - T)))
        d.line([(L, y0), (w - R, y0)], fill=(50, 55, 70))
    for s, rgb, _ in series:
        ok = np.isfinite(s)
        xs = L + (t[ok] - t0) / (t1 - t0) * (w - R - L)
        ys = T + (hi - s[ok]) / (hi - lo) * (h - B - T)
        pts = [(int(round(x)), int(round(y))) for x, y in zip(xs, ys)]
        if len(pts) == 1:
            pts = pts * 2
        if pts:
            d.line(pts, fill=rgb)
    a = np.array(im)
    x = _text(a, L, 6, title + " ", (200, 200, 210))
    for _, rgb, name in series:
        a[8:14, x:x + 10] = rgb
        x = _text(a, x + 14, 6, name + " ", (200, 200, 210))
    _text(a, 4, T, _fmt(hi), (160, 160, 170), 1)
    _text(a, 4, h - B - 5, _fmt(lo), (160, 160, 170), 1)
    _text(a, 4, (T + h - B) // 2, "J", (160, 160, 170))
    _text(a, L, h - B + 6, _fmt(t0), (160, 160, 170), 1)
    tx = _fmt(t1) + " s"
    _text(a, w - R - 4 * len(tx), h - B + 6, tx, (160, 160, 170), 1)
    out = Image.fromarray(a)
    if path is not None:
        _mkdir(path)
        out.save(path)
    return out
