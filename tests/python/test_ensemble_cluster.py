"""Ensembles on Dask and Ray (make test-ensemble, which installs the extras first; CI
runs it): the members give the state hashes of the serial run, bit for bit, and a Dask
worker killed mid-member costs nothing but time. Everything listens on 127.0.0.1 only.

Without the extras these tests are skipped, except with LP_REQUIRE_EXTRAS=1 (CI), where
a missing extra is a failure."""
import os
import signal
import threading
import time

import pytest

import libparticle as lp

STEPS = 40
SEEDS = range(8)


def need(mod):
    try:
        return __import__(mod)
    except ImportError:
        if os.environ.get("LP_REQUIRE_EXTRAS") == "1":
            raise
        pytest.skip("%s is not installed (make test-ensemble installs it)" % mod)


def listening(table, loopback):
    """Local addresses of the LISTEN sockets (state 0A) of a /proc/net/tcp table that
    are not on the loopback."""
    out = set()
    for line in table.splitlines()[1:]:
        f = line.split()
        if len(f) > 3 and f[3] == "0A" and f[1].split(":")[0] not in loopback:
            out.add(f[1])
    return out


def open_listeners():
    """(table, local address) of the TCP sockets listening on anything but the loopback."""
    out = set()
    for name, loop in (("tcp", ("0100007F",)), ("tcp6", ("00000000000000000000000001000000",
                                                          "0000000000000000FFFF00000100007F"))):
        try:
            table = open("/proc/net/" + name).read()
        except OSError:
            continue
        out |= {(name, a) for a in listening(table, loop)}
    return out


class Watch:
    """Samples the non-loopback listeners while a sweep runs (a thread)."""

    def __init__(self):
        self.before = open_listeners()
        self.seen, self.stop = set(), threading.Event()
        self.th = threading.Thread(target=self._run, daemon=True)
        self.th.start()

    def _run(self):
        while not self.stop.wait(0.2):
            self.seen |= open_listeners()

    def new(self):
        self.stop.set()
        self.th.join()
        return self.seen - self.before


@pytest.fixture(scope="module")
def serial():
    return lp.ensemble.run("flock", seeds=SEEDS, steps=STEPS, executor="serial").hashes


def test_listener_check_can_fail():
    """The parser of /proc/net/tcp above sees a socket listening on 0.0.0.0 (a made-up
    table: no server is opened for it) and ignores 127.0.0.1 and non-listening ones."""
    table = ("  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt\n"
             "   0: 00000000:1F90 00000000:0000 0A 00000000:00000000 00:00000000 00000000\n"
             "   1: 0100007F:1F91 00000000:0000 0A 00000000:00000000 00:00000000 00000000\n"
             "   2: 0200000A:1F92 0100000A:0050 01 00000000:00000000 00:00000000 00000000\n")
    assert listening(table, ("0100007F",)) == {"00000000:1F90"}


def test_dask_local_cluster_equals_serial(serial, tmp_path):
    need("distributed")
    watch = Watch()
    res = lp.ensemble.run("flock", seeds=SEEDS, steps=STEPS, executor="dask", workers=2,
                          out=str(tmp_path / "d"))
    assert watch.new() == set(), "the local cluster must listen on 127.0.0.1 only"
    assert res.hashes == serial
    assert len({r["pid"] for r in res.rows}) == 2, "both workers should have run members"


def test_ray_local_equals_serial(serial, tmp_path):
    need("ray")
    watch = Watch()
    res = lp.ensemble.run("flock", seeds=SEEDS, steps=STEPS, executor="ray", workers=2,
                          out=str(tmp_path / "r"))
    assert watch.new() == set(), "the local Ray must listen on 127.0.0.1 only"
    assert res.hashes == serial
    assert all(r["pid"] != os.getpid() for r in res.rows)


def test_killed_dask_worker_member_runs_elsewhere(tmp_path):
    """A LocalCluster of 2 worker processes (the test's own, passed as address); one is
    SIGKILLed while it runs a member. Dask reschedules the member on a live worker: every
    member completes, the hashes equal serial, and no temporary file remains."""
    need("distributed")
    import logging
    from dask.distributed import Client, LocalCluster

    steps = 120
    ref = lp.ensemble.run("flock", seeds=6, steps=steps, executor="serial").hashes
    out = str(tmp_path / "k")
    killed = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        pids = client.run(os.getpid)

        def killer():
            t_end = time.time() + 60
            while time.time() < t_end and not killed:
                # a worker with a member in hand (one thread each: it is running it)
                busy = {w: ks for w, ks in client.processing().items() if ks}
                if busy:
                    w = sorted(busy)[0]
                    os.kill(pids[w], signal.SIGKILL)
                    killed.append(pids[w])
                time.sleep(0.02)

        th = threading.Thread(target=killer, daemon=True)
        th.start()
        res = lp.ensemble.run("flock", seeds=6, steps=steps, executor="dask", address=client,
                              out=out)
        th.join()
    assert killed, "no worker was killed: the test did not test anything"
    assert [r["status"] for r in res.rows] == ["done"] * 6
    assert res.hashes == ref
    assert [p for p in os.listdir(out) if ".tmp" in p] == []
