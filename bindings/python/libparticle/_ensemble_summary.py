"""The summary of an ensemble (lp.ensemble; docs/ensembles.md): the scalars of a member
from its frames, the summary table (CSV, Parquet), the manifest's JSON, the mean and
spread over seeds, the plot of a scalar against a swept parameter."""
import csv
import json
import math
import os

import numpy as np

from ._ensemble_member import load_member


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


# ---- the summary table and the manifest's file ------------------------------------------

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
    from .ensemble import EnsembleError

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
