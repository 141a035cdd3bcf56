"""Executors for study cells: a local process pool (default) and Ray.

Each worker runs one torch thread and one BLAS thread; parallelism comes from processes. A cell is
a pure function of its configuration, so both executors give the same rows.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from tqdm import tqdm

EXECUTORS = ("local", "ray")


def _init_worker() -> None:
    from suite.threads import limit_threads

    limit_threads()


def execute(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    progress: bool = True,
    desc: str = "cells",
) -> Iterator[Any]:
    """Yield ``fn(item)`` for every item, in completion order."""
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {executor!r}")
    if workers < 1:
        raise ValueError(f"workers must be an integer ≥ 1, got {workers}")
    bar = tqdm(total=len(items), desc=desc, unit="cell", disable=not progress)
    try:
        if executor == "ray":
            yield from _ray(fn, items, workers, address, bar)
        elif workers == 1 or len(items) <= 1:
            for item in items:
                yield fn(item)
                bar.update(1)
        else:
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(workers, mp_context=context, initializer=_init_worker) as pool:
                futures = [pool.submit(fn, item) for item in items]
                for future in as_completed(futures):
                    yield future.result()
                    bar.update(1)
    finally:
        bar.close()


def _ray(
    fn: Callable[[Any], Any], items: Sequence[Any], workers: int, address: str | None, bar: Any
) -> Iterator[Any]:
    try:
        import ray
    except ImportError:
        raise ValueError("executor: 'ray' needs Ray installed: pip install -e '.[ray]'") from None
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(_ray_call)
        pending = [remote.remote(fn, item) for item in items]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)
                bar.update(1)
    finally:
        if started:
            ray.shutdown()


def _ray_call(fn: Callable[[Any], Any], item: Any) -> Any:
    _init_worker()
    return fn(item)
