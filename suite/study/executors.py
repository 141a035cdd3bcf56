"""Executors for study cells: a local process pool (default) and Ray.

Each worker runs one torch thread and one BLAS thread; parallelism comes from processes. A cell is
a pure function of its configuration, so both executors give the same rows.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from tqdm import tqdm

EXECUTORS = ("local", "ray")


class ItemFailed(RuntimeError):
    """``fn(items[index])`` raised; the other items were cancelled (see ``execute``)."""

    def __init__(self, index: int, error: BaseException) -> None:
        super().__init__(f"item {index} failed: {type(error).__name__}: {error}")
        self.index = index
        self.error = error


class WorkerDied(RuntimeError):
    """A worker process died (killed, or out of memory); which item it ran is not known, only the
    ``unfinished`` ones."""

    def __init__(self, unfinished: list[int]) -> None:
        super().__init__(f"a worker process died; unfinished items {unfinished}")
        self.unfinished = unfinished


def _init_worker(parent: int | None = None) -> None:
    import threading

    from suite.threads import limit_threads

    limit_threads()
    # a worker draws no progress bar, so tqdm's lock need not be a process-shared semaphore:
    # one made here would be left registered when the worker is stopped (Ctrl-C), and the
    # resource tracker would warn of "leaked semaphore objects"
    tqdm.set_lock(threading.RLock())
    if parent is not None:
        _die_with_parent(parent)


def _die_with_parent(parent: int) -> None:
    """On Linux, ask the kernel to end this worker when its parent dies (PR_SET_PDEATHSIG), so a
    killed study leaves no workers behind."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        # 1 = PR_SET_PDEATHSIG; a worker is started from the thread that submits (and consumes)
        done = libc.prctl(ctypes.c_int(1), ctypes.c_ulong(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        return
    if done == 0 and os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def execute(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    progress: bool = True,
    desc: str = "cells",
) -> Iterator[Any]:
    """Yield ``fn(item)`` for every item, in completion order.

    The first item that raises stops the run: the items not started are cancelled, the running
    ones are stopped, and ``ItemFailed`` names the item (the results already yielded stand).
    """
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {executor!r}")
    if workers < 1:
        raise ValueError(f"workers must be an integer ≥ 1, got {workers}")
    # nothing to run draws no bar (it would print "0cell" twice)
    bar = tqdm(total=len(items), desc=desc, unit="cell", disable=not progress or not items)
    try:
        if executor == "ray":
            yield from _ray(fn, items, workers, address, bar)
        elif workers == 1 or len(items) <= 1:
            for index, item in enumerate(items):
                try:
                    result = fn(item)
                except Exception as err:
                    raise ItemFailed(index, err) from err
                yield result
                _advance(bar)
        else:
            context = multiprocessing.get_context("spawn")
            pool = ProcessPoolExecutor(
                workers, mp_context=context, initializer=_init_worker, initargs=(os.getpid(),)
            )
            completed = False
            try:
                futures = {pool.submit(fn, item): i for i, item in enumerate(items)}
                finished: set[int] = set()
                for future in as_completed(futures):
                    try:
                        result = future.result()
                    except BrokenProcessPool as err:  # every unfinished item fails with it
                        unfinished = sorted(set(futures.values()) - finished)
                        raise WorkerDied(unfinished) from err
                    except Exception as err:
                        raise ItemFailed(futures[future], err) from err
                    finished.add(futures[future])
                    yield result
                    _advance(bar)
                completed = True
            finally:
                if completed:  # idle workers exit on their own, releasing the pool's queues
                    pool.shutdown(wait=True)
                else:
                    _stop(pool)
    finally:
        bar.close()


def _advance(bar: Any) -> None:
    """One more item done. The last one is counted without drawing: ``close`` draws the final
    line, so it is printed once (twice in a log, where no carriage return hides the first)."""
    if bar.total is not None and bar.n + 1 >= bar.total:
        bar.n += 1
    else:
        bar.update(1)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now (not after their current item)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # no public API for this
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)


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
        index = {ref: i for i, ref in enumerate(pending)}
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    result = ray.get(ref)
                except Exception as err:
                    for other in pending:
                        ray.cancel(other, force=True)
                    raise ItemFailed(index[ref], err) from err
                yield result
                _advance(bar)
    finally:
        if started:
            ray.shutdown()


def _ray_call(fn: Callable[[Any], Any], item: Any) -> Any:
    _init_worker(None)
    return fn(item)
