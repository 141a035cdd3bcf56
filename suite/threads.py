"""One BLAS thread and one torch thread per process: parallelism comes from processes."""

from __future__ import annotations

import os
import sys
from typing import Any

_LIMITER: Any = None


def limit_threads(n: int = 1) -> None:
    """Limit BLAS/OpenMP (and torch, if imported) to ``n`` threads in this process."""
    global _LIMITER
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, str(n))
    from threadpoolctl import threadpool_limits

    _LIMITER = threadpool_limits(n)  # kept alive: the limit lasts as long as the object
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(n)
