#!/usr/bin/env python3
"""Runs the four peer benchmarks (tools/bench/peers) one after the other, each in its own
process with this interpreter (`make bench-peers` uses .venv-peers), and writes
OUT/table.md (the summary), OUT/<problem>.log and .json, and OUT/dam_break_fronts.png.

    python tools/bench/peers/run_all.py --out build/bench-peers [--only sph,flocking]
"""
import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from common import lp, load, machine, CLOCK, fmt  # noqa: E402

SCRIPTS = [("integration", "integration.py"), ("granular", "granular.py"),
           ("flocking", "flocking.py"), ("sph", "sph_dam_break.py")]


def summary(res):
    """Markdown lines of the short table: one row per problem and size."""
    out = ["| problem | size | peer | peer | libparticle | peer time / libparticle time |",
           "|---|---|---|---:|---:|---:|"]
    r = res.get("integration")
    if r:
        lib = {x["n"]: x for x in r["rows"] if x["code"] == "libparticle"}
        for x in r["rows"]:
            if x["code"].startswith("libparticle"):
                continue
            out.append("| integration (gravity + drag, 100 steps) | N = %.0e | %s | %.3g p-steps/s "
                       "| %.3g p-steps/s | %.2f |" % (x["n"], x["code"], x["psps"],
                                                     lib[x["n"]]["psps"], x["ratio"]))
    r = res.get("granular")
    if r:
        for x in r["rows"]:
            if x["code"].startswith("pymunk"):
                mine = [y for y in r["rows"] if y["code"] == "libparticle" and y["n"] == x["n"]]
                ms = mine[0]["per_step"] if mine else None
                out.append("| granular (circles into a box) | N = %.0e | %s | %.2f ms/step | %s | %s |"
                           % (x["n"], x["code"], 1e3 * x["per_step"],
                              "not done (lp.Contacts, issue 18)" if ms is None else
                              "%.2f ms/step" % (1e3 * ms), fmt(x.get("ratio"), "%.2f")))
    r = res.get("flocking")
    if r:
        for case in ("small", "large"):
            rows = {x["code"]: x for x in r["rows"] if x["case"] == case}
            if "Mesa" in rows:
                out.append("| flocking (ABM comparison, %s) | 100 steps | Mesa | %.3f s/run | "
                           "%.3f s/run | %.1f |" % (case, rows["Mesa"]["median_s"],
                                                    rows["libparticle"]["median_s"],
                                                    rows["Mesa"]["ratio"]))
        b = r.get("big")
        if b:
            out.append("| flocking, libparticle alone | %d boids, 100 steps | | | %.3g pairs/s "
                       "(%.1f s) | |" % (b["n"], b["pairs_per_s"], b["seconds"]))
    r = res.get("sph")
    if r and len(r["rows"]) > 1:
        lib, peer = r["rows"][0], r["rows"][1]
        out.append("| SPH dam break (PySPH dam_break_2d) | %d + %d particles | PySPH | %.0f s per "
                   "sim. s | %.0f s per sim. s | %.2f |" % (lib["n_fluid"], lib["n_wall"],
                                                           peer["per_sim_second"],
                                                           lib["per_sim_second"], peer["ratio"]))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="build/bench-peers")
    ap.add_argument("--only", default=None, help="comma-separated problems")
    a = ap.parse_args(argv)
    if lp.PRECISION != "double":  # every peer computes in float64
        print("run_all: the libparticle extension in the path is the %s build; the peers "
              "compute in double: build it with `make python` (make bench-peers does)"
              % lp.PRECISION)
        return 2
    os.makedirs(a.out, exist_ok=True)
    only = set(a.only.split(",")) if a.only else None
    t0 = time.time()
    load0 = load()
    res, failed = {}, []
    for name, script in SCRIPTS:
        js = os.path.join(a.out, name + ".json")
        if only and name not in only:
            if os.path.exists(js):  # the summary keeps the other problems' last results
                with open(js) as f:
                    res[name] = json.load(f)
                print("== %s: not run now; the summary uses %s (%s)"
                      % (name, js, res[name].get("date")))
            continue
        args = [sys.executable, os.path.join(HERE, script), "--json", js]
        if name == "sph":
            args += ["--plot", os.path.join(a.out, "dam_break_fronts.png")]
        print("== %s (%.0f s)" % (" ".join(args[1:]), time.time() - t0), flush=True)
        with open(os.path.join(a.out, name + ".log"), "w") as log:
            p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            for line in p.stdout:
                sys.stdout.write(line)
                log.write(line)
            rc = p.wait()
        if rc != 0:
            failed.append(name)
        if os.path.exists(js):
            with open(js) as f:
                res[name] = json.load(f)
    lines = ["# Peer benchmarks (make bench-peers)", "",
             "%s; %s; load average %s at the start, %s at the end; %s; %.0f s in all."
             % (time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(t0)), machine(), load0, load(),
                CLOCK, time.time() - t0), ""] + summary(res)
    lines += [""] + ["- %s: run %s, load average %s at its start, %s at its end, %s"
                     % (k, r.get("date"), r.get("load_start"), r.get("load_end"), r.get("clock"))
                     for k, r in res.items()]
    if failed:
        lines += ["", "FAILED: %s" % ", ".join(failed)]
    with open(os.path.join(a.out, "table.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    print("written: %s" % os.path.join(a.out, "table.md"))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
