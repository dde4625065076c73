"""One ensemble member: running it where an executor put it, its file (lp.ensemble;
docs/ensembles.md). The row a member returns is its file's meta record."""
import json
import os
import time as _time
import uuid

import numpy as np

#: version of the member file and the manifest
FORMAT = 1


# ---- a member and its file -------------------------------------------------------------------------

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


def _lost_row(spec, n, why="its worker process died"):
    return {"format": FORMAT, "index": spec["index"], "name": spec["name"], "key": spec["key"],
            "params": spec["params"], "seed": spec["seed"], "steps": spec["steps"],
            "dt": spec["dt"], "every": spec["every"], "steps_done": 0, "status": "failed",
            "error": "%s (%d times)" % (why, n), "state_hash": None, "wall": 0.0,
            "transient": True}
