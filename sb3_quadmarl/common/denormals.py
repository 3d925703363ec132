"""Flush-to-zero on every CPU thread torch computes on (its OpenMP workers too), and put back."""

from __future__ import annotations

import ctypes
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import lru_cache
from typing import TypeVar

import torch as th

_BODY = ctypes.CFUNCTYPE(None, ctypes.c_void_p)
_TINY, _ONE = [1e-310], [1.0]  # in lists: operands Python cannot fold at compile time
T = TypeVar("T")


@lru_cache(maxsize=None)
def _libgomp() -> ctypes.CDLL | None:
    """The GNU OpenMP runtime torch loaded into this process (Linux wheels bundle one), if any."""
    try:
        with open("/proc/self/maps") as handle:
            paths = sorted(set(re.findall(r"/\S*libgomp[^/\s]*\.so[.\d]*", handle.read())))
    except OSError:
        return None
    if not paths:
        return None
    lib = ctypes.CDLL(paths[0])  # the already-loaded copy: dlopen returns the same handle
    lib.GOMP_parallel.argtypes = [_BODY, ctypes.c_void_p, ctypes.c_uint, ctypes.c_uint]
    lib.GOMP_parallel.restype = None
    lib.omp_get_thread_num.restype = ctypes.c_int
    return lib


def on_every_thread(fn: Callable[[int], T]) -> list[T]:
    """``fn(n)`` on the calling thread (n = 0) and on each of torch's OpenMP workers, in thread
    order; the caller only where torch runs one thread or no GNU OpenMP (whose workers persist,
    so a register set in a region of the same size stays set).

    :param fn: what to run, given the thread's number in the team.
    """
    threads = th.get_num_threads()
    lib = _libgomp() if threads > 1 else None
    if lib is None:
        return [fn(0)]
    results: dict[int, T] = {}

    def body(_: int | None) -> None:
        n = lib.omp_get_thread_num()
        results[n] = fn(n)

    lib.GOMP_parallel(_BODY(body), None, threads, 0)
    return [results[n] for n in sorted(results)]


def flushes_denormals() -> bool:
    """Whether the calling thread flushes denormals to zero (1e-310 * 1 gives 0)."""
    return _TINY[0] * _ONE[0] == 0.0


def flush_denormal_states() -> list[bool]:
    """:func:`flushes_denormals` on every thread of :func:`on_every_thread`, in its order."""
    return on_every_thread(lambda _: flushes_denormals())


def set_flush_denormal_all_threads(enabled: bool = True) -> int:
    """``torch.set_flush_denormal(enabled)`` on every torch thread; returns how many threads were
    set (0 where the CPU has no such mode).

    :param enabled: flush (True) or keep (False) denormal numbers.
    """
    if not th.set_flush_denormal(enabled):
        return 0
    return len(on_every_thread(lambda _: th.set_flush_denormal(enabled)))


@contextmanager
def flush_denormal_scope(enabled: bool = True) -> Iterator[None]:
    """Flush-to-zero as ``enabled`` on every torch thread inside the block; on leaving it each
    thread gets back its setting (a thread that joined inside the block, the caller's).

    :param enabled: flush (True) or keep (False) denormals inside the block.
    """
    previous = flush_denormal_states()
    set_flush_denormal_all_threads(enabled)
    try:
        yield
    finally:
        if th.set_flush_denormal(previous[0]):
            on_every_thread(lambda n: th.set_flush_denormal(previous[n] if n < len(previous) else previous[0]))
