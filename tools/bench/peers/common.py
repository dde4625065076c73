"""Shared helpers of the peer benchmarks (tools/bench/peers): where libparticle is, the
machine and its load, timing, and the JSON record each script leaves for run_all.py.

Every script imports its peer packages lazily, inside the function that runs the peer,
so that its libparticle side (``--quick``) runs in the project's own .venv without any
peer installed (tests/python/test_bench_peers.py does that from `make test`)."""
import json
import os
import platform
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))

try:  # an installed package or PYTHONPATH first, else the tree's (make python builds it)
    import libparticle as lp  # noqa: F401
except ImportError:
    sys.path.insert(0, os.path.join(ROOT, "bindings", "python"))
    import libparticle as lp  # noqa: F401,E402


def load():
    """The 1, 5 and 15 minute load averages, as a string."""
    try:
        return "%.2f %.2f %.2f" % os.getloadavg()
    except OSError:
        return "n/a"


def machine():
    """One line naming the machine: CPU model, core count, OS, Python."""
    cpu = platform.processor() or "cpu"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return "%s, %d cores, %s %s, Python %s" % (cpu, os.cpu_count() or 0, platform.system(),
                                             platform.release(), platform.python_version())


#: the clock of every timing: the process's CPU time (the machine is shared: CPU time
#: leaves out the time the scheduler gives to other jobs; every code timed is run on one
#: thread), or wall time with BENCH_WALL=1 (the convention of tools/bench/)
USE_WALL = os.environ.get("BENCH_WALL") == "1"
CLOCK = "wall time" if USE_WALL else "CPU time of the process"


def wall():
    return time.perf_counter() if USE_WALL else time.process_time()


def header(title, matched, unmatched):
    """Prints the problem, the settings matched with the peer and those that could not be."""
    print("=" * 78)
    print(title)
    print("machine:", machine())
    print("load average at start:", load())
    print("clock:", CLOCK)
    print("libparticle: %s precision, extension %s" % (lp.PRECISION, lp.__file__))
    print("matched:")
    for m in matched:
        print("  -", m)
    print("not matched:")
    for m in unmatched:
        print("  -", m)


def ratio(peer, mine):
    """peer time / libparticle time (> 1: libparticle is faster), or None."""
    if peer is None or mine is None or mine <= 0:
        return None
    return peer / mine


def fmt(x, spec="%.3g"):
    return "n/a" if x is None else spec % x


def save(path, record):
    """Writes the script's record (a dict) as JSON for run_all.py."""
    if not path:
        return
    record = dict(record)
    record.setdefault("load_end", load())
    record.setdefault("clock", CLOCK)
    record.setdefault("machine", machine())
    record.setdefault("date", time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    with open(path, "w") as f:
        json.dump(record, f, indent=1, default=float)
