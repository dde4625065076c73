"""Hostile input from Python, round two (issue 16): each reproduction of the adversarial
pass is a test here.

References: the memory bound of a load is the C library's documented formula
(snapshot.h: 16 bytes per snapshot byte + what the world holds + 1 MiB), checked
through the bytes the world's own heap hands out (World._memory, exact counts); "nothing
changed" is the snapshot bytes before and after, compared exactly; the numbers of a
refused call are compared bit for bit.
"""
import struct
import threading

import numpy as np
import pytest

import libparticle as lp
from libparticle import ffi, lib


def _fnv(data):
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def _refix(b):
    """Header payload length and FNV-1a 64 checksum of a forged snapshot (format 2)."""
    b[16:24] = struct.pack("<Q", len(b) - 32)
    b[24:32] = struct.pack("<Q", _fnv(bytes(b[:24]) + bytes(b[32:])))
    return bytes(b)


def _slot_bomb(nslots):
    """An empty world with 17 plugin columns of 4096 bytes, given `nslots` retired slots
    (4 bytes of snapshot each): on the old loader every slot cost a 70 KB row."""
    w = lp.World(capacity=1)
    idx = ffi.new("int *")
    with w._lock:
        for c in range(17):
            assert lib.ps_world_add_column(w._w, b"col%c" % (97 + c), 4096, idx) == lib.PS_OK
    b = bytearray(w.snapshot())
    b[40:44] = struct.pack("<I", nslots)  # payload: u64 count, then u32 nslots
    b += b"\xff" * (4 * nslots)
    return _refix(b)


@pytest.mark.parametrize("nslots", [1000, 20000])
def test_restore_of_a_slot_bomb_is_refused_within_the_bound(nslots):
    data = _slot_bomb(nslots)
    w = lp.World()
    w.spawn([[1.0, 2.0, 3.0]])
    w._set_memory_limit(256 << 20)  # a broken loader fails here, not the machine
    before = w.snapshot()
    with pytest.raises(lp.CapacityError, match="limit"):
        w.restore(data)
    assert w.snapshot() == before


def test_restore_takes_a_limit():
    w = lp.World()
    w.spawn(np.arange(300.0).reshape(100, 3))
    data = w.snapshot()
    with pytest.raises(lp.CapacityError, match="limit"):
        w.restore(data, max_bytes=10_000)
    assert w.snapshot() == data
    w.restore(data, max_bytes=64 << 20)
    assert w.snapshot() == data
    w.restore(data)
    for bad in (0, -1):
        with pytest.raises(ValueError):
            w.restore(data, max_bytes=bad)
    for bad in (1.5, "10", True):
        with pytest.raises(TypeError):
            w.restore(data, max_bytes=bad)


def test_refused_set_mass_writes_nothing():
    """A denormal mass (1/m infinite) in a batch: the whole batch is refused before any
    row is written (the C batch setter validates every value, then commits)."""
    w = lp.World()
    ids = w.spawn(np.zeros((3, 3)), mass=[1.0, 1.5, 2.5])
    before = w.snapshot()
    tiny = 1e-310 if lp.PRECISION == "double" else 1e-40
    with pytest.raises(lp.ParticleError):
        w.set_mass(ids[:2], [2.0, tiny])
    assert w.snapshot() == before
    w.set_mass(ids[:2], [2.0, 3.0])
    assert list(w.mass) == [2.0, 3.0, 2.5]
