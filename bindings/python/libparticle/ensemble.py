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
import glob
import hashlib
import itertools
import json
import math
import os
import re

import numpy as np

# the parts, by concern: one member and its file; the summary (scalars, table, plot);
# the executors. Their public names are this module's.
from ._ensemble_member import FORMAT, _read_meta, _run_member, load_member  # noqa: F401
from ._ensemble_summary import (SCALARS, _META_SCALARS, _cell, _columns, _scalars,  # noqa: F401
                                _write_csv, _write_json, _write_parquet, plot_scalar,
                                stats)
from ._ensemble_executors import EXTRAS, _BACKENDS, _need  # noqa: F401

__all__ = ["run", "grid", "members", "load", "load_member", "Result", "EnsembleError",
           "EXECUTORS", "SCALARS", "FORMAT", "plot_scalar", "stats"]

EXECUTORS = ("serial", "process", "dask", "ray")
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
    # the member runner as this module has it now (a test may replace it; forks inherit it)
    results = _BACKENDS[executor](todo, min(workers, len(todo)), address, retries,
                                  _run_member) if todo else iter(())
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
