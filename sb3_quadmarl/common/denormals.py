"""Flush-to-zero on every CPU thread torch computes on, not only the calling one."""

from __future__ import annotations

import ctypes
import re
from functools import lru_cache

import torch as th

_BODY = ctypes.CFUNCTYPE(None, ctypes.c_void_p)


@lru_cache(maxsize=None)
def _libgomp() -> ctypes.CDLL | None:
    """The GNU OpenMP runtime torch loaded into this process (Linux wheels bundle one), if any."""
    try:
        maps = open("/proc/self/maps").read()
    except OSError:
        return None
    paths = sorted(set(re.findall(r"/\S*libgomp[^/\s]*\.so[.\d]*", maps)))
    if not paths:
        return None
    lib = ctypes.CDLL(paths[0])  # the already-loaded copy: dlopen returns the same handle
    lib.GOMP_parallel.argtypes = [_BODY, ctypes.c_void_p, ctypes.c_uint, ctypes.c_uint]
    lib.GOMP_parallel.restype = None
    return lib


def set_flush_denormal_all_threads(enabled: bool = True) -> int:
    """``torch.set_flush_denormal(enabled)`` on the calling thread and on each of torch's OpenMP
    worker threads; returns how many threads were set (0 where the CPU has no such mode).

    The flush-to-zero bits live in each thread's own MXCSR register, and torch only sets the
    caller's: with two or more intra-op threads, the workers' share of every parallel op kept
    meeting the slow denormal path (a CTDE critic's AdamW step with 2.1 % of its state
    denormal: 1.75 ms with the main thread flushed, 0.61 ms with both; docs/benchmarks.md). GNU OpenMP (torch's Linux
    runtime) keeps its worker threads, so setting the bits once inside a parallel region of
    the same size lasts; LLVM/Intel OpenMP copy the caller's bits into every region anyway.
    """
    if not th.set_flush_denormal(enabled):
        return 0
    threads = th.get_num_threads()
    lib = _libgomp() if threads > 1 else None
    if lib is None:
        return 1
    done: list[int] = []

    def body(_: int | None) -> None:
        th.set_flush_denormal(enabled)
        done.append(1)

    lib.GOMP_parallel(_BODY(body), None, threads, 0)
    return len(done)
