"""One BLAS thread and one torch thread per process: parallelism comes from processes.

``limit_threads`` also asks glibc's allocator to keep freed memory (``keep_freed_memory``): the
planners and the VecEnv make and drop arrays of tens of MiB many times a second, and a fresh
mapping for each one costs a page fault per 4 KiB on first touch (a third of the distilled
rollout's scoring time on the bench's machine; see docs/bench.md).
"""

from __future__ import annotations

import ctypes
import os
import sys
from typing import Any

_LIMITER: Any = None

#: glibc ``mallopt`` parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
#: allocations up to this size come from the heap, and freed memory stays there up to this size
KEEP_BYTES = 1 << 30


def keep_freed_memory() -> bool:
    """Let glibc serve allocations up to ``KEEP_BYTES`` from its heap and keep what is freed
    there for the next one, instead of mapping fresh pages for every large array and returning
    them when it is freed; the process's memory stays at its peak. Changes no value. True where
    it took effect (Linux with glibc), False elsewhere."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    ok = mallopt(_M_MMAP_THRESHOLD, KEEP_BYTES) == 1
    return bool(mallopt(_M_TRIM_THRESHOLD, KEEP_BYTES) == 1 and ok)


def limit_threads(n: int = 1) -> None:
    """Limit BLAS/OpenMP (and torch, if imported) to ``n`` threads in this process."""
    global _LIMITER
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, str(n))
    from threadpoolctl import threadpool_limits

    _LIMITER = threadpool_limits(n)  # kept alive: the limit lasts as long as the object
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(n)
    keep_freed_memory()
