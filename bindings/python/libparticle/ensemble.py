"""Ensembles: many independent runs of one scene (docs/ensembles.md).

    import libparticle as lp
    res = lp.ensemble.run("dam_break", params=lp.ensemble.grid(**{"fluid.viscosity":
                          [0.05, 0.1, 0.2]}), seeds=range(4), executor="process",
                          out="sweep/")
    res.rows            # one dict per member: params, seed, state_hash, status, wall...
    res.table()         # {column: list} of the summary (sweep/summary.csv)

Members are scene x parameter sets x seeds. A member is built and stepped with the scene
module (``Scene.from_dict(...).build()``, ``Simulation.step``), so a member on any
executor is the same computation as a serial run and gives the same state hash.

Executors: ``"serial"`` (this process), ``"process"`` (the default: the standard
library's process pool), ``"dask"`` (dask.distributed: a LocalCluster on 127.0.0.1, or
the scheduler at ``address``) and ``"ray"`` (a local Ray on 127.0.0.1, or the cluster
at ``address``). Dask and Ray are optional extras (``libparticle[dask]``,
``libparticle[ray]``).

With ``out``: one file per member, ``member-NNNN.npz`` (frames of ids, positions and
velocities every ``every`` steps, the final mass, and a JSON ``meta`` record: params,
seed, state hash, status, error, wall time...), written under a temporary name and then
renamed; ``manifest.json`` (the arguments, every member and its status, what is missing);
``summary.csv`` (and ``summary.parquet`` when pyarrow is installed); with ``plot``, a
PNG of one scalar against a swept parameter. A rerun with the same arguments skips the
members whose file is complete and runs the others.

Faults: a member that fails (a bad parameter value, a non-finite state, any exception)
is recorded with its error (status "failed") and the others go on; a worker process
that dies mid-member has the member run again by another worker (up to ``retries``
times); Ctrl-C stops the sweep leaving only complete member files and a manifest whose
``missing`` lists the members still to run.
"""
import contextlib
import csv
import glob
import hashlib
import itertools
import json
import math
import os
import re
import sys
import time as _time
import uuid

import numpy as np

__all__ = ["run", "grid", "members", "load", "load_member", "Result", "EnsembleError",
           "EXECUTORS", "SCALARS", "FORMAT", "plot_scalar", "stats"]

EXECUTORS = ("serial", "process", "dask", "ray")
#: version of the member file and the manifest
FORMAT = 1
#: what to install for an optional executor: (module, the pip line)
EXTRAS = {"dask": ("dask.distributed", 'pip install "libparticle[dask]" '
                   '(or: pip install "dask[distributed]")'),
          "ray": ("ray", 'pip install "libparticle[ray]" (or: pip install ray)')}
_STATUS_FINAL = ("done", "failed")


class EnsembleError(ValueError):
    """Arguments of an ensemble that cannot be run (one line)."""


class MissingExtraError(EnsembleError, ImportError):
    """An executor whose optional package is not installed."""


# ---- members ----------------------------------------------------------------------------

def grid(**axes):
    """Every combination of the axes' values: ``grid(**{"plane.restitution": [0.2, 0.5],
    "world.dt": [0.01]})`` -> a list of parameter dicts (in row-major order)."""
    keys = list(axes)
    for k in keys:
        v = axes[k]
        if isinstance(v, (str, bytes)) or not hasattr(v, "__iter__"):
            raise EnsembleError("grid: %s: expected a list of values, got %r" % (k, v))
    vals = [list(axes[k]) for k in keys]
    for k, v in zip(keys, vals):
        if not v:
            raise EnsembleError("grid: %s: no values" % k)
    return [dict(zip(keys, combo)) for combo in itertools.product(*vals)]


_INDEXED = re.compile(r"^(particles|systems|colliders)\[(\d+)\]$")
_LISTS = {"particles": "kind", "systems": "type", "colliders": "type"}


def _plain(v):
    """A parameter value as plain JSON-able Python (numpy scalars and arrays too)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.bool_,)):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (str, bool, int, float)) or v is None:
        return v
    raise EnsembleError("parameter value %r: expected a number, boolean, string or list" % (v,))


def _targets(d, key):
    """The tables a parameter key names and the key inside them. Keys: ``world.dt``,
    ``systems[1].kd``, ``colliders[0].restitution``, ``particles[0].count``, or a type
    (system or collider) / kind (particle set) name, ``plane.restitution``, meaning every
    table of that type."""
    head, dot, leaf = key.rpartition(".")
    if not dot or not head or not leaf:
        raise EnsembleError("parameter %r: expected TABLE.KEY, e.g. world.dt, "
                            "colliders[0].restitution or plane.restitution" % key)
    if head in ("world", "output"):
        return [d.setdefault(head, {})], leaf
    m = _INDEXED.match(head)
    if m:
        items = d.get(m.group(1), [])
        i = int(m.group(2))
        if i >= len(items):
            raise EnsembleError("parameter %r: the scene has %d %s" % (key, len(items),
                                                                       m.group(1)))
        return [items[i]], leaf
    found = []
    for lst, field in _LISTS.items():
        found += [t for t in d.get(lst, []) if t.get(field) == head]
    if not found:
        have = sorted({t.get(f) for lst, f in _LISTS.items() for t in d.get(lst, [])})
        raise EnsembleError("parameter %r: the scene has no %r system, collider or particle "
                            "set (it has: %s; or use world.KEY, systems[i].KEY...)"
                            % (key, head, ", ".join(str(h) for h in have) or "nothing"))
    return found, leaf


def _apply(d, params):
    for key, value in params.items():
        tables, leaf = _targets(d, key)
        for t in tables:
            t[leaf] = value


def _check_keys(d, params, source):
    """A key the scene's tables do not have fails every member: refuse it now (a bad value
    fails only its members, when they run)."""
    from .scene import Scene, SceneError
    try:
        Scene.from_dict(d, source=source)
    except SceneError as e:
        if e.reason.startswith("unknown key"):
            raise EnsembleError("parameter %s: %s" % (
                ", ".join(k for k in params if k.rpartition(".")[2] in e.path) or
                ", ".join(params), "%s: %s" % (e.path, e.reason))) from None


def _scene_dict(scene):
    from .scene import Scene
    if isinstance(scene, Scene):
        return scene.to_dict(), scene.source, scene.name
    if isinstance(scene, dict):
        sc = Scene.from_dict(scene)
        return sc.to_dict(), sc.source, sc.name
    if isinstance(scene, (str, os.PathLike)):
        sc = Scene.load(os.fspath(scene))
        return sc.to_dict(), sc.source, sc.name
    raise EnsembleError("scene: expected a Scene, a scene file, a bundled scene's name or a "
                        "dict, got %s" % type(scene).__name__)


def _key(obj):
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]


def members(scene, params=None, seeds=None, steps=None, dt=None, every=None):
    """The members an ensemble runs, as dicts (index, name, params, seed, steps, dt, every,
    key, scene: the member's full scene dict). Raises EnsembleError for arguments that
    would fail every member (an unknown parameter key, a bad seed or step count); a bad
    parameter value fails only its members, when they run."""
    from . import _core
    base, source, name = _scene_dict(scene)
    if params is None:
        params = [{}]
    elif isinstance(params, dict):
        params = grid(**params)
    params = [dict((str(k), _plain(v)) for k, v in p.items()) for p in params]
    if not params:
        raise EnsembleError("params: no parameter sets")
    world = base.get("world", {})
    if seeds is None:
        seeds = [world.get("seed", 0)]
    elif isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        seeds = range(int(seeds))
    seeds = list(seeds)
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or not 0 <= s < 2 ** 64:
            raise EnsembleError("seeds: expected integers in [0, 2^64), got %r" % (s,))
    if not seeds:
        raise EnsembleError("seeds: no seeds")
    if len(set(int(s) for s in seeds)) != len(seeds):
        raise EnsembleError("seeds: the same seed twice")
    for p in params:
        if "world.seed" in p:
            raise EnsembleError("parameter world.seed: give the seeds with seeds= (--seeds)")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, (int, np.integer))
                              or steps < 0):
        raise EnsembleError("steps: expected an integer >= 0, got %r" % (steps,))
    if dt is not None and not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise EnsembleError("dt: expected a number > 0, got %r" % (dt,))
    steps = int(world.get("steps", 240) if steps is None else steps)
    dt = float(world.get("dt", 1.0 / 60.0) if dt is None else dt)
    if every is None:
        every = base.get("output", {}).get("states_every", 10)
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise EnsembleError("every: expected an integer >= 1, got %r" % (every,))
    out = []
    import copy
    for p in params:
        d = copy.deepcopy(base)
        _apply(d, p)
        _check_keys(d, p, source)
        for s in seeds:
            m = copy.deepcopy(d)
            w = m.setdefault("world", {})
            w["seed"], w["steps"], w["dt"] = int(s), steps, dt
            k = len(out)
            out.append({"index": k, "name": "member-%04d" % k, "params": p, "seed": int(s),
                        "steps": steps, "dt": dt, "every": int(every), "source": source,
                        "scene_name": name, "scene": m,
                        "key": _key({"format": FORMAT, "scene": m, "every": int(every),
                                     "precision": _core.PRECISION})})
    return out


# ---- one member -------------------------------------------------------------------------

def _run_member(spec, path=None):
    """Runs one member; writes its file atomically when `path` is given. Returns its row
    (the meta record, no frames). Never raises for a failing member: the error is in the
    row. Runs in whichever process the executor chose."""
    import libparticle as lp
    from .scene import Scene, SceneError

    started, t0 = _time.time(), _time.perf_counter()
    frames = {"step": [], "time": [], "ids": [], "pos": [], "vel": []}
    status, error, w = "done", None, None

    def record(k):
        frames["step"].append(k)
        frames["time"].append(w.time)
        frames["ids"].append(np.array(w.ids, dtype=np.uint64))
        frames["pos"].append(np.array(w.pos, dtype=np.float64))
        frames["vel"].append(np.array(w.vel, dtype=np.float64))

    steps, every, done = spec["steps"], spec["every"], 0
    try:
        sim = Scene.from_dict(spec["scene"], source=spec["source"]).build()
        w = sim.world
        record(0)
        for k in range(1, steps + 1):
            sim.step()
            done = k
            if k % every == 0 or k == steps:
                record(k)
    except SceneError as e:
        status, error = "failed", "bad parameter: %s" % e
    except lp.ParticleError as e:
        status, error = "failed", "%s at step %d: %s" % (type(e).__name__, done + 1,
                                                         str(e).splitlines()[0] if str(e) else "")
    except Exception as e:  # noqa: BLE001 - a member's failure must not stop the others
        status, error = "failed", "%s: %s" % (type(e).__name__, e)
    wall = _time.perf_counter() - t0
    row = {"format": FORMAT, "index": spec["index"], "name": spec["name"], "key": spec["key"],
           "params": spec["params"], "seed": spec["seed"], "steps": steps, "dt": spec["dt"],
           "every": every, "steps_done": done, "status": status, "error": error,
           "state_hash": None, "particles": None, "time": None, "kinetic": None,
           "potential": None, "wall": wall, "started": started, "pid": os.getpid(),
           "host": os.uname().nodename if hasattr(os, "uname") else ""}
    if w is not None:
        row.update(state_hash="0x%016x" % w.state_hash(), particles=len(w), time=w.time,
                   kinetic=w.kinetic_energy(), potential=w.potential_energy())
    if path is not None:
        _write_member(path, row, frames, None if w is None else np.array(w.mass))
    return row


def _write_member(path, row, frames, mass):
    n = len(frames["step"])
    counts = np.array([len(i) for i in frames["ids"]], dtype=np.int64)
    arrays = {
        "meta": np.array(json.dumps(row, sort_keys=True)),
        "step": np.array(frames["step"], dtype=np.int64),
        "time": np.array(frames["time"], dtype=np.float64),
        "count": counts,
        "offsets": np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        "ids": np.concatenate(frames["ids"]) if n else np.zeros(0, np.uint64),
        "pos": np.concatenate(frames["pos"]) if n else np.zeros((0, 3)),
        "vel": np.concatenate(frames["vel"]) if n else np.zeros((0, 3)),
        "mass": np.zeros(0) if mass is None else mass.astype(np.float64),
    }
    d = os.path.dirname(os.path.abspath(path))
    tmp = os.path.join(d, ".%s.tmp-%d-%s" % (os.path.basename(path), os.getpid(),
                                             uuid.uuid4().hex[:8]))
    try:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def load_member(path):
    """A member file as a dict: ``meta`` (its record) and ``frames``, a list of dicts
    (step, time, ids, pos, vel), plus ``mass`` (at the end)."""
    with np.load(path, allow_pickle=False) as z:
        a = {k: z[k] for k in ("meta", "offsets", "step", "time", "ids", "pos", "vel", "mass")}
    off = a["offsets"]
    frames = [{"step": int(a["step"][k]), "time": float(a["time"][k]),
               "ids": a["ids"][off[k]:off[k + 1]], "pos": a["pos"][off[k]:off[k + 1]],
               "vel": a["vel"][off[k]:off[k + 1]]} for k in range(len(a["step"]))]
    return {"meta": json.loads(str(a["meta"])), "frames": frames, "mass": a["mass"]}


def _read_meta(path):
    try:
        with np.load(path, allow_pickle=False) as z:
            return json.loads(str(z["meta"]))
    except Exception:  # noqa: BLE001 - an unreadable file is a member to run again
        return None


# ---- scalars of a member, from its frames -----------------------------------------------

def _order(vel):
    s = np.sqrt(np.einsum("ij,ij->i", vel, vel))
    ok = s > 0
    if not ok.any():
        return float("nan")
    u = vel[ok] / s[ok, None]
    return float(np.linalg.norm(u.mean(axis=0)))


def _rebound(frames):
    """The highest mean height after the first bounce: after the first frame at which
    the mean vertical velocity turns from downward to upward."""
    vy = [float(f["vel"][:, 1].mean()) if len(f["vel"]) else 0.0 for f in frames]
    for k in range(1, len(vy)):
        if vy[k - 1] < 0 <= vy[k]:
            return float(max(f["pos"][:, 1].mean() for f in frames[k:]))
    return float("nan")


def _final(fn):
    def scalar(frames):
        f = frames[-1] if frames else None
        return float("nan") if f is None or not len(f["pos"]) else float(fn(f))
    return scalar


#: scalars the summary has for every member, computed from its frames (the last frame
#: unless said otherwise); the meta record adds kinetic, potential, particles, time, wall
SCALARS = {
    "order": (_final(lambda f: _order(f["vel"])),
              "polar order parameter |mean unit velocity| (Vicsek et al. 1995)"),
    "x_max": (_final(lambda f: f["pos"][:, 0].max()), "largest x (a surge front), m"),
    "y_max": (_final(lambda f: f["pos"][:, 1].max()), "largest y, m"),
    "y_mean": (_final(lambda f: f["pos"][:, 1].mean()), "mean height, m"),
    "speed_mean": (_final(lambda f: np.sqrt(np.einsum("ij,ij->i", f["vel"], f["vel"])).mean()),
                   "mean speed, m/s"),
    "rebound": (_rebound, "highest mean height after the first bounce (over the frames), m"),
}
_META_SCALARS = ("kinetic", "potential", "particles", "time", "wall")


def _scalars(path, extra=None):
    m = load_member(path)
    out = {k: fn(m["frames"]) for k, (fn, _) in SCALARS.items()}
    for k, fn in (extra or {}).items():
        out[k] = float(fn(m))
    return out


# ---- the result ---------------------------------------------------------------------------

class Result:
    """What an ensemble did: ``rows`` (one dict per member, in member order: index, name,
    params, seed, status, error, state_hash, wall, ...), ``out`` (the directory or
    None), ``files`` ({kind: path}: manifest, summary, parquet, plot), ``ran`` /
    ``skipped`` (indices run now / found complete), ``missing`` (indices without a
    result: an interrupted sweep)."""

    def __init__(self, rows, out=None, files=None, ran=(), skipped=(), missing=(),
                 executor=None):
        self.rows, self.out, self.files = rows, out, dict(files or {})
        self.ran, self.skipped, self.missing = list(ran), list(skipped), list(missing)
        self.executor = executor

    def __len__(self):
        return len(self.rows)

    def __iter__(self):
        return iter(self.rows)

    def __getitem__(self, i):
        return self.rows[i]

    @property
    def hashes(self):
        return [r.get("state_hash") for r in self.rows]

    @property
    def failed(self):
        return [r["index"] for r in self.rows if r.get("status") == "failed"]

    def table(self):
        """The summary as {column: list of values} (the columns of summary.csv)."""
        cols = _columns(self.rows)
        return {c: [_cell(r, c) for r in self.rows] for c in cols}

    def __repr__(self):
        n = len(self.rows)
        done = sum(r.get("status") == "done" for r in self.rows)
        return "<ensemble.Result: %d members, %d done, %d failed, %d missing>" % (
            n, done, len(self.failed), len(self.missing))


def _columns(rows):
    pkeys = []
    for r in rows:
        for k in r.get("params", {}):
            if k not in pkeys:
                pkeys.append(k)
    cols = ["index", "name", "seed"] + pkeys + ["status", "error", "state_hash", "steps_done"]
    cols += [c for c in _META_SCALARS if any(c in r for r in rows)]
    for r in rows:
        for k in r.get("scalars", {}):
            if k not in cols:
                cols.append(k)
    return cols


def _cell(r, c):
    if c in r.get("params", {}):
        return r["params"][c]
    if c in r.get("scalars", {}):
        return r["scalars"][c]
    return r.get(c)


def _write_csv(path, rows):
    cols = _columns(rows)
    tmp = path + ".tmp-%d" % os.getpid()
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        wr = csv.writer(f)
        wr.writerow(cols)
        for r in rows:
            vals = []
            for c in cols:
                v = _cell(r, c)
                vals.append("" if v is None else (repr(v) if isinstance(v, float) else
                                                  json.dumps(v) if isinstance(v, list) else v))
            wr.writerow(vals)
    os.replace(tmp, path)
    return path


def _write_parquet(path, rows):
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    cols = _columns(rows)
    data = {}
    for c in cols:
        vals = [_cell(r, c) for r in rows]
        if any(isinstance(v, (list, dict)) for v in vals):
            vals = [None if v is None else json.dumps(v) for v in vals]
        data[c] = vals
    tmp = path + ".tmp-%d" % os.getpid()
    pq.write_table(pa.table(data), tmp)
    os.replace(tmp, path)
    return path


def _write_json(path, obj):
    tmp = path + ".tmp-%d" % os.getpid()
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(obj, f, indent=1, sort_keys=True)
        f.write("\n")
    os.replace(tmp, path)
    return path


def load(out):
    """The Result of a sweep directory, from its manifest and member files."""
    path = os.path.join(out, "manifest.json")
    try:
        with open(path, encoding="utf-8") as f:
            man = json.load(f)
    except (OSError, ValueError) as e:
        raise EnsembleError("%s: cannot read the manifest: %s" % (path, e)) from None
    rows = []
    for m in man["members"]:
        meta = _read_meta(os.path.join(out, m["file"]))
        rows.append(meta if meta is not None and meta.get("key") == m["key"] else
                    dict(m, status="missing"))
    return Result(rows, out=out, missing=man.get("missing", []),
                  files={"manifest": path}, executor=man.get("executor"))


def stats(rows, scalar):
    """Mean and spread of a summary column over the seeds of each parameter set: a list of
    dicts (params, n, mean, std (sample, ddof 1; nan for one member), min, max), in the
    members' order. Only finished members with a finite value count."""
    groups = {}
    for r in rows:
        key = json.dumps(r.get("params", {}), sort_keys=True)
        g = groups.setdefault(key, {"params": r.get("params", {}), "values": []})
        v = _cell(r, scalar) if r.get("status") == "done" else None
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            g["values"].append(float(v))
    out = []
    for g in groups.values():
        v = np.array(g["values"])
        out.append({"params": g["params"], "n": len(v),
                    "mean": float(v.mean()) if len(v) else float("nan"),
                    "std": float(v.std(ddof=1)) if len(v) > 1 else float("nan"),
                    "min": float(v.min()) if len(v) else float("nan"),
                    "max": float(v.max()) if len(v) else float("nan")})
    return out


# ---- the plot -----------------------------------------------------------------------------

def plot_scalar(rows, scalar, against, path, size=(480, 320), title=None):
    """A PNG of `scalar` (a summary column) against the parameter `against`: every member
    a dot, the mean over the members sharing a value a line. Pillow; returns the path."""
    from PIL import Image, ImageDraw
    from . import render

    pts = []
    for r in rows:
        if r.get("status") != "done" or against not in r.get("params", {}):
            continue
        x, y = r["params"][against], _cell(r, scalar)
        if isinstance(x, (int, float)) and isinstance(y, (int, float)) and \
                math.isfinite(x) and math.isfinite(y):
            pts.append((float(x), float(y)))
    if not pts:
        raise EnsembleError("plot: no finished member has a finite %s and a numeric %s"
                            % (scalar, against))
    xs, ys = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
    w, h = int(size[0]), int(size[1])
    L, R, T, B = 64, 16, 28, 30
    x0, x1 = float(xs.min()), float(xs.max())
    y0, y1 = float(ys.min()), float(ys.max())
    if not x1 > x0:
        x0, x1 = x0 - 1.0, x1 + 1.0
    if not y1 > y0:
        y0, y1 = y0 - 1.0, y1 + 1.0
    pad = 0.05 * (y1 - y0)
    y0, y1 = y0 - pad, y1 + pad

    def px(x, y):
        return (int(round(L + (x - x0) / (x1 - x0) * (w - R - L))),
                int(round(T + (y1 - y) / (y1 - y0) * (h - B - T))))

    im = Image.new("RGB", (w, h), render.BACKGROUND)
    d = ImageDraw.Draw(im)
    d.rectangle([L, T, w - R, h - B], outline=(90, 95, 110))
    ux = np.unique(xs)
    means = [float(ys[xs == u].mean()) for u in ux]
    if len(ux) > 1:
        d.line([px(u, m) for u, m in zip(ux, means)], fill=(255, 150, 60), width=2)
    for x, y in pts:
        cx, cy = px(x, y)
        d.ellipse([cx - 3, cy - 3, cx + 3, cy + 3], fill=(90, 170, 255))
    a = np.array(im)
    render._text(a, L, 8, title or ("%s against %s" % (scalar, against)), (200, 200, 210))
    render._text(a, 4, T, render._fmt(y1), (160, 160, 170), 1)
    render._text(a, 4, h - B - 5, render._fmt(y0), (160, 160, 170), 1)
    render._text(a, L, h - B + 6, render._fmt(x0), (160, 160, 170), 1)
    tx = render._fmt(x1)
    render._text(a, w - R - 4 * len(tx), h - B + 6, tx, (160, 160, 170), 1)
    render._text(a, (L + w - R) // 2 - 4 * len(against) // 2, h - B + 16, against,
                 (160, 160, 170), 1)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    Image.fromarray(a).save(path)
    return path


# ---- executors ----------------------------------------------------------------------------

def _need(executor):
    mod, line = EXTRAS[executor]
    try:
        __import__(mod)
    except ImportError:
        raise MissingExtraError("executor %r needs the optional package %s: %s"
                                % (executor, mod.split(".")[0], line)) from None
    return sys.modules[mod]


def _ignore_sigint():
    """Worker processes leave Ctrl-C to the sweep's own process (which stops them)."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _serial(jobs, workers, address, retries):
    for spec, path in jobs:
        yield spec, _run_member(spec, path)


def _process(jobs, workers, address, retries):
    """The standard library's process pool, at most `workers` members in flight (so the
    members lost with a dead worker are exactly the ones in flight); a broken pool is
    replaced and its members run again, each at most `retries` more times."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    # fork when nothing else runs in this process (quick, and a plain script needs no
    # `if __name__ == "__main__":` guard); spawn when threads run (forking them is unsafe)
    import threading
    ctx = multiprocessing.get_context(
        "fork" if threading.active_count() == 1 and "fork" in
        multiprocessing.get_all_start_methods() else "spawn")
    queue = list(jobs)
    lost = {}
    pool = None
    # Ctrl-C while the pool's locks are held (in `wait`, in `submit`) can leave one of
    # them taken, and then the pool's shutdown never returns: the handler only notes it,
    # and it is raised here, between the pool's calls (the wait below polls for it).
    import signal
    interrupted = []
    old_handler = None
    if threading.current_thread() is threading.main_thread():
        old_handler = signal.signal(signal.SIGINT, lambda signum, frame: interrupted.append(signum))
    try:
        while queue:
            pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                       initializer=_ignore_sigint)
            inflight = {}
            broken = False
            while queue or inflight:
                while queue and len(inflight) < workers and not broken:
                    spec, path = queue.pop(0)
                    try:
                        inflight[pool.submit(_run_member, spec, path)] = (spec, path)
                    except BrokenProcessPool:
                        queue.insert(0, (spec, path))
                        broken = True
                if not inflight:
                    break
                done = ()
                while not done:
                    if interrupted:
                        raise KeyboardInterrupt
                    done, _ = wait(list(inflight), timeout=0.1, return_when=FIRST_COMPLETED)
                for fut in done:
                    spec, path = inflight.pop(fut)
                    try:
                        row = fut.result()
                        row["attempts"] = lost.get(spec["index"], 0) + 1
                        yield spec, row
                        if interrupted:  # while the caller had the row
                            raise KeyboardInterrupt
                    except BrokenProcessPool:
                        broken = True
                        lost[spec["index"]] = lost.get(spec["index"], 0) + 1
                        if lost[spec["index"]] > retries:
                            yield spec, _lost_row(spec, lost[spec["index"]])
                        else:
                            queue.insert(0, (spec, path))
                if broken and not inflight:
                    break
            pool.shutdown(wait=True)
            pool = None
    finally:
        if old_handler is not None:
            signal.signal(signal.SIGINT, old_handler)
        if pool is not None:  # interrupted: stop the workers now
            procs = list(getattr(pool, "_processes", {}).values())
            for p in procs:
                p.terminate()
            for p in procs:
                p.join(5)
                if p.is_alive():
                    p.kill()
            pool.shutdown(wait=True, cancel_futures=True)


def _lost_row(spec, n, why="its worker process died"):
    return {"format": FORMAT, "index": spec["index"], "name": spec["name"], "key": spec["key"],
            "params": spec["params"], "seed": spec["seed"], "steps": spec["steps"],
            "dt": spec["dt"], "every": spec["every"], "steps_done": 0, "status": "failed",
            "error": "%s (%d times)" % (why, n), "state_hash": None, "wall": 0.0,
            "transient": True}


def _dask(jobs, workers, address, retries):
    _need("dask")
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if isinstance(address, Client):
        client = address
    elif address is None:
        import logging
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None,
                               silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        client = Client(address)
    futs = {}
    try:
        for spec, path in jobs:
            f = client.submit(_run_member, spec, path, key="lp-%s-%s" % (spec["name"],
                                                                         uuid.uuid4().hex[:8]),
                              pure=False, retries=retries)
            futs[f] = spec
        for fut in as_completed(list(futs)):
            spec = futs[fut]
            try:
                yield spec, fut.result()
            except Exception as e:  # noqa: BLE001 - e.g. KilledWorker after the retries
                yield spec, _lost_row(spec, retries + 1, "%s: %s" % (type(e).__name__, e))
    finally:
        for f in futs:
            f.cancel()
        if client is not address:
            client.close()
        if cluster is not None:
            cluster.close()


@contextlib.contextmanager
def _ray_one_machine(env=None):
    """While it is entered, Ray treats this machine as a one-machine cluster: it binds its
    servers to 127.0.0.1 and leaves a loopback address as it is. On Linux Ray otherwise
    takes the node's address from the network, binds to that, and rewrites 127.0.0.1 in
    an address to connect to into it (the switch is the one Ray uses on macOS and
    Windows). `env`: more variables for the same time (the local Ray's processes inherit
    the environment of the ray.init call)."""
    from ray._private import ray_constants

    env = dict(env or {}, **{ray_constants.ENABLE_RAY_CLUSTERS_ENV_VAR: "0"})
    old_env = {k: os.environ.get(k) for k in env}
    old_flag = ray_constants.ENABLE_RAY_CLUSTER
    os.environ.update(env)
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        ray_constants.ENABLE_RAY_CLUSTER = old_flag
        for k, v in old_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _loopback(address):
    """Whether a Ray address ("host:port") names this machine's loopback."""
    import ipaddress

    if not isinstance(address, str) or "://" in address or ":" not in address:
        return False
    host = address.rsplit(":", 1)[0].strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _ray_local_init(ray, workers):
    """A local Ray whose servers all listen on 127.0.0.1 (:func:`_ray_one_machine`),
    dashboard off. The workers import libparticle from where this process does: through
    PYTHONPATH in the environment the local Ray's processes inherit. Not through a
    runtime_env: a task with one waits for a worker started for that env (about 5 s here
    before the first member ran) while the workers Ray started with the node sit idle."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path = os.pathsep.join([here] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
                                     if p])
    with _ray_one_machine({"PYTHONPATH": path}):
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)


def _ray(jobs, workers, address, retries):
    ray = _need("ray")
    started = False
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if not ray.is_initialized():
        if address is None:
            _ray_local_init(ray, workers)
        elif _loopback(address):  # a Ray on this machine only (as the local one is)
            with _ray_one_machine():
                ray.init(address=address)
        else:
            ray.init(address=address)
        started = True
    remote = ray.remote(num_cpus=1, max_retries=retries)(_run_member)
    refs = {}
    try:
        for spec, path in jobs:
            refs[remote.remote(spec, path)] = spec
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                spec = refs[ref]
                try:
                    yield spec, ray.get(ref)
                except Exception as e:  # noqa: BLE001 - a worker lost past the retries
                    yield spec, _lost_row(spec, retries + 1, "%s: %s" % (type(e).__name__, e))
    finally:
        for ref in refs:
            try:
                ray.cancel(ref, force=True)
            except Exception:  # noqa: BLE001 - already finished
                pass
        if started:
            ray.shutdown()


_BACKENDS = {"serial": _serial, "process": _process, "dask": _dask, "ray": _ray}


# ---- the sweep ------------------------------------------------------------------------------

def _clean_tmp(out):
    for p in glob.glob(os.path.join(out, ".member-*.tmp-*")) + \
            glob.glob(os.path.join(out, "*.tmp-*")):
        try:
            os.unlink(p)
        except OSError:
            pass


def run(scene, params=None, seeds=None, steps=None, dt=None, executor="process",
        address=None, out=None, every=None, workers=None, retries=2, progress=False,
        plot=None, against=None, scalars=None, dry_run=False, rerun_failed=False):
    """Runs every member of scene x params x seeds; returns a :class:`Result`.

    scene: a Scene, a scene file, a bundled scene's name or a dict. params: a list of
    {key: value} (keys ``world.dt``, ``colliders[0].restitution``, ``plane.restitution``
    ...), or a dict {key: [values]}, the grid of those axes (:func:`grid`); None: the
    scene as it is.
    seeds: a list of world seeds, or N for 0..N-1; None: the scene's seed. steps, dt:
    override the scene's. every: a frame every N steps (default: the scene's [output]
    states_every, else 10; the first and last steps always). executor: "serial",
    "process" (default), "dask", "ray"; address: a running Dask scheduler (or a
    dask.distributed.Client) or Ray cluster; None: a local one with `workers` workers
    (default: the CPU count). out: the directory of member files, manifest and summary
    (None: nothing is written). retries: how often a member whose worker died runs
    again. progress: a bar over members. plot: a summary column to plot against the
    swept parameter `against` (default: the first one with several values). scalars:
    {name: fn(member) -> float} more summary columns, fn gets :func:`load_member`'s dict.
    dry_run: only list the members (rows with status "planned"). rerun_failed: run again
    the members recorded as failed (by default a failure is a result and is kept)."""
    if executor not in EXECUTORS:
        raise EnsembleError("executor: expected one of %s, got %r" % (", ".join(EXECUTORS),
                                                                     executor))
    if executor in EXTRAS:
        _need(executor)
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise EnsembleError("workers: expected an integer >= 1, got %r" % (workers,))
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise EnsembleError("retries: expected an integer >= 0, got %r" % (retries,))
    if executor in ("serial", "process") and address is not None:
        raise EnsembleError("address: only the dask and ray executors take one")
    specs = members(scene, params, seeds, steps, dt, every)
    swept = [k for k in specs[0]["params"] if len({json.dumps(s["params"].get(k))
                                                   for s in specs}) > 1]
    if plot is not None:
        if out is None:
            raise EnsembleError("plot: needs out= (the plot is a file in it)")
        if plot not in SCALARS and plot not in _META_SCALARS and plot not in (scalars or {}):
            raise EnsembleError("plot: no scalar %r (have: %s)" % (
                plot, ", ".join(list(SCALARS) + list(_META_SCALARS) + list(scalars or {}))))
        against = against or (swept[0] if swept else None)
        if against is None or against not in specs[0]["params"]:
            raise EnsembleError("plot: needs a swept parameter to plot against (have: %s)"
                                % (", ".join(specs[0]["params"]) or "none"))
    if dry_run:
        rows = []
        for s in specs:
            r = {k: s[k] for k in ("index", "name", "params", "seed", "steps", "dt", "every")}
            meta = None if out is None else _read_meta(os.path.join(out, s["name"] + ".npz"))
            r["status"] = "complete" if meta is not None and meta.get("key") == s["key"] \
                and meta.get("status") in _STATUS_FINAL else "planned"
            rows.append(r)
        return Result(rows, out=out, missing=[r["index"] for r in rows
                                              if r["status"] == "planned"], executor=executor)

    rows = [None] * len(specs)
    skipped = []
    man_path = None
    if out is not None:
        os.makedirs(out, exist_ok=True)
        _clean_tmp(out)
        man_path = os.path.join(out, "manifest.json")
        for s in specs:
            meta = _read_meta(os.path.join(out, s["name"] + ".npz"))
            if meta is not None and meta.get("key") == s["key"] and \
                    meta.get("status") in _STATUS_FINAL and \
                    not (rerun_failed and meta.get("status") == "failed"):
                rows[s["index"]] = meta
                skipped.append(s["index"])
    common = {"format": FORMAT, "scene": specs[0]["source"], "scene_name": specs[0]["scene_name"],
              "steps": specs[0]["steps"], "dt": specs[0]["dt"], "every": specs[0]["every"],
              "params": list({json.dumps(s["params"], sort_keys=True): s["params"]
                              for s in specs}.values()),
              "seeds": sorted({s["seed"] for s in specs}), "executor": executor,
              "swept": swept}

    def manifest(state):
        if man_path is None:
            return
        ms = []
        for s in specs:
            r = rows[s["index"]]
            ms.append({"index": s["index"], "name": s["name"], "file": s["name"] + ".npz",
                       "key": s["key"], "params": s["params"], "seed": s["seed"],
                       "status": "missing" if r is None else r["status"],
                       "error": None if r is None else r.get("error"),
                       "state_hash": None if r is None else r.get("state_hash")})
        _write_json(man_path, dict(common, state=state, members=ms,
                                   missing=[m["index"] for m in ms if m["status"] == "missing"],
                                   failed=[m["index"] for m in ms if m["status"] == "failed"]))

    todo = [(s, None if out is None else os.path.join(out, s["name"] + ".npz"))
            for s in specs if rows[s["index"]] is None]
    ran = []
    bar = None
    if progress:
        from tqdm.auto import tqdm

        class _Bar(tqdm):
            monitor_interval = 0  # no monitor thread: the process pool may fork
        bar = _Bar(total=len(specs), initial=len(skipped), unit="member",
                   desc="%s (%s)" % (specs[0]["scene_name"], executor), leave=False,
                   mininterval=0, miniters=1)  # a member is a while: show each one
    manifest("running")
    state = "interrupted"
    results = _BACKENDS[executor](todo, min(workers, len(todo)), address, retries) \
        if todo else iter(())
    try:
        for spec, row in results:
            rows[spec["index"]] = row
            ran.append(spec["index"])
            if bar is not None:
                bar.update(1)
                if row["status"] == "failed":
                    bar.write("%s %s failed: %s" % (spec["name"], _params_str(spec),
                                                    row["error"]))
            manifest("running")
        state = "complete"
    finally:
        if hasattr(results, "close"):
            results.close()
        if bar is not None:
            bar.close()
        if out is not None:
            _clean_tmp(out)
            # the files are the truth: a member finished during the interrupt counts
            for s in specs:
                if rows[s["index"]] is None:
                    meta = _read_meta(os.path.join(out, s["name"] + ".npz"))
                    if meta is not None and meta.get("key") == s["key"]:
                        rows[s["index"]] = meta
            manifest(state if all(r is not None for r in rows) else "interrupted")
    files = {}
    if out is not None:
        files["manifest"] = man_path
        for r in rows:
            if r["status"] == "done" and not r.get("transient"):
                r["scalars"] = _scalars(os.path.join(out, r["name"] + ".npz"), scalars)
        files["summary"] = _write_csv(os.path.join(out, "summary.csv"), rows)
        pq = _write_parquet(os.path.join(out, "summary.parquet"), rows)
        if pq:
            files["parquet"] = pq
        if plot is not None:
            files["plot"] = plot_scalar(rows, plot, against, os.path.join(out, "%s-vs-%s.png" % (plot, against)))
    return Result(rows, out=out, files=files, ran=ran, skipped=skipped, executor=executor)


def _params_str(spec):
    p = ", ".join("%s=%s" % kv for kv in spec["params"].items())
    return "(%sseed %d)" % (p + ", " if p else "", spec["seed"])
