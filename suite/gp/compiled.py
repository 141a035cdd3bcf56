"""Compiled kernels (numba) for the hot paths of ``suite.gp.batched`` and ``suite.env.batch``.

A push of E worlds is a handful of batched products and factorisations (BLAS and LAPACK, through
numpy) and, around them, gathers, masks and stores over the (K·E, n, N) rows. Done as numpy
calls, those passes take as long as the products (each is a separate sweep over memory, a
temporary and a call); ``gather``, ``finish``, ``columns``, ``block``, ``plan_finish`` and
``flush`` do each group in one sweep. They move and select values, multiply by 0 or 1, compare,
and sum squares in the order numpy's ``einsum`` sums them: a push gives the same bits through them
as through numpy, so a learner's observations do not change by a bit (``tests/test_gp.py`` checks
it on random worlds).

``greedy`` is the rollout planner's base-policy step (``BatchedPlan.greedy``: the 8 gains from the
pending block, deterministic SSPG's choice, the placement) in one pass per world. Its sums may be
reordered, so its values agree with the numpy path's to rounding (1e-12 in the tests), which the
planner's tie tolerances absorb: the same moves.

``ENABLED`` is False where numba is missing or ``SUITE_COMPILED=0`` is set; the numpy path is then
the one that runs, and it stays the reference the tests compare with.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

#: where numba keeps the compiled kernels: the user's cache, never the installed package
CACHE_DIR = (
    Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "mfis-suite" / "numba"
)
os.environ.setdefault("NUMBA_CACHE_DIR", str(CACHE_DIR))

try:  # numba is a dependency; a checkout without it runs the numpy path
    from numba import njit
except ImportError:  # pragma: no cover - exercised where numba is absent
    njit = None  # type: ignore[assignment]

#: whether ``BatchedConditioner.push`` uses the kernels
ENABLED = njit is not None and os.environ.get("SUITE_COMPILED", "1") != "0"


def _kernel(**options: Any) -> Callable[[Callable], Callable]:
    """numba's ``njit`` with its cache where a cache folder can be written, without elsewhere
    (the kernels are then compiled once per process)."""

    def decorate(function: Callable) -> Callable:
        try:
            return njit(cache=True, nogil=True, **options)(function)
        except RuntimeError:  # no writable cache folder
            return njit(cache=False, nogil=True, **options)(function)

    return decorate


if njit is not None:

    @_kernel()
    def gather(
        flat: np.ndarray,
        rows: np.ndarray,
        cells: np.ndarray,
        fresh: np.ndarray,
        v: np.ndarray,
        k: int,
        g: np.ndarray,
        vb: np.ndarray,
    ) -> None:
        """g[w, i] = flat[rows[w, i]] and vb[w, i, l] = v[w, l, cells[w, i]] (l < k), each
        multiplied by fresh[w, i] (1 or 0), as ``push`` gathers and masks them."""
        n_worlds, n = cells.shape
        n_cells = flat.shape[1]
        for w in range(n_worlds):
            for i in range(n):
                f = 1.0 if fresh[w, i] else 0.0
                src = flat[rows[w, i]]
                dst = g[w, i]
                for col in range(n_cells):
                    dst[col] = src[col] * f
            for j in range(k):
                row = v[w, j]
                for i in range(n):
                    f = 1.0 if fresh[w, i] else 0.0
                    vb[w, i, j] = row[cells[w, i]] * f

    @_kernel()
    def finish(
        new: np.ndarray,
        chol: np.ndarray,
        cells: np.ndarray,
        fresh: np.ndarray,
        conditioned: np.ndarray,
        tiny: float,
        v: np.ndarray,
        k: int,
        diag: np.ndarray,
    ) -> None:
        """``push``'s passes over the new rows L⁻¹G (K·E, n, N), in place, in its order:
        magnitudes below ``tiny`` to 0, the columns of conditioned cells times 0, each fresh
        cell's column set to its factor row, the rows stored at v[:, k : k + n], their squares
        summed over the block (in row order, as ``np.einsum`` sums them) off ``diag``; then the
        fresh cells of the first E worlds marked ``conditioned`` (E, N) and every matrix's
        ``diag`` set to 0 on the conditioned cells."""
        n_worlds, n, n_cells = new.shape
        n_base = conditioned.shape[0]
        for w in range(n_worlds):
            seen = conditioned[w % n_base]
            for j in range(n):
                row = new[w, j]
                for col in range(n_cells):
                    x = row[col]
                    if abs(x) < tiny:
                        x = 0.0
                    if seen[col]:
                        x = x * 0.0
                    row[col] = x
            for i in range(n):
                if fresh[w, i]:
                    c = cells[w, i]
                    for j in range(n):
                        new[w, j, c] = chol[w, i, j]
            for j in range(n):
                v[w, k + j, :] = new[w, j, :]
            for col in range(n_cells):
                acc = 0.0
                for j in range(n):
                    acc += new[w, j, col] * new[w, j, col]
                diag[w, col] = diag[w, col] - acc
        for e in range(n_base):
            for i in range(n):
                if fresh[e, i]:
                    conditioned[e, cells[e, i]] = True
        for w in range(n_worlds):
            seen = conditioned[w % n_base]
            for col in range(n_cells):
                if seen[col]:
                    diag[w, col] = 0.0

    @_kernel()
    def columns(v: np.ndarray, k: int, cells: np.ndarray, out: np.ndarray) -> None:
        """out[w, l, j] = v[w, l, cells[w, j]] for l < k: the whitened rows at the cells."""
        n_worlds, m = cells.shape
        for w in range(n_worlds):
            for j in range(k):
                row = v[w, j]
                dst = out[w, j]
                for a in range(m):
                    dst[a] = row[cells[w, a]]

    @_kernel()
    def block(flat: np.ndarray, which: np.ndarray, cells: np.ndarray, out: np.ndarray) -> None:
        """out[w, a, b] = M_which[w][cells[w, a], cells[w, b]]: each world's matrix on its
        cells (``flat`` the matrices' rows, (K·N, N))."""
        n_worlds, m = cells.shape
        n_cells = flat.shape[1]
        for w in range(n_worlds):
            base = which[w] * n_cells
            for a in range(m):
                row = flat[base + cells[w, a]]
                for b in range(m):
                    out[w, a, b] = row[cells[w, b]]

    @_kernel()
    def flush(a: np.ndarray, tiny: float) -> None:
        """Entries of magnitude below ``tiny`` to 0, in place (``flush_tiny``), a flat view."""
        for i in range(a.size):
            if abs(a[i]) < tiny:
                a[i] = 0.0

    @_kernel()
    def plan_finish(
        new: np.ndarray,
        vt: np.ndarray,
        v: np.ndarray,
        k: int,
        diag: np.ndarray,
        cells: np.ndarray,
        fresh: np.ndarray,
    ) -> None:
        """``PlanConditioner.push``'s passes over its new rows (W, n, N): stored cells first
        (``vt[:, :, k : k + n]``) and rows first (``v[:, k : k + n]``), their squares summed
        over the block (in row order) off ``diag``, and ``diag`` set to 0 at each fresh cell."""
        n_worlds, n, n_cells = new.shape
        for w in range(n_worlds):
            for j in range(n):
                v[w, k + j, :] = new[w, j, :]
            for col in range(n_cells):
                acc = 0.0
                for j in range(n):
                    x = new[w, j, col]
                    vt[w, col, k + j] = x
                    acc += x * x
                diag[w, col] = diag[w, col] - acc
            for i in range(n):
                if fresh[w, i]:
                    diag[w, cells[w, i]] = 0.0

    # the lookahead's sums may be reordered (SIMD): its values agree with the numpy path's to
    # rounding, which the rollout's tie tolerances absorb (tests/test_gp.py compares them)
    @_kernel(fastmath={"reassoc", "contract"})
    def greedy(
        here: np.ndarray,
        targets: np.ndarray,
        on_grid: np.ndarray,
        taken: np.ndarray,
        n_matrices: int,
        which: np.ndarray,
        flat: np.ndarray,
        diag: np.ndarray,
        vt: np.ndarray,
        k: int,
        b: int,
        pc: np.ndarray,
        pf: np.ndarray,
        linv: np.ndarray,
        vp: np.ndarray,
        lam: np.ndarray,
        tie_tol: float,
        out_cell: np.ndarray,
        out_reward: np.ndarray,
    ) -> bool:
        """``BatchedPlan.gains`` of each world's 8 moves from ``here`` (E,), deterministic SSPG's
        choice among them (the largest gain, the lowest move within ``tie_tol`` of it) and
        ``BatchedPlan.place`` of it, in one pass per world: the chosen cell and its reward go to
        ``out_cell`` and ``out_reward``, and the pending block (``pc``, ``pf``, ``linv``, ``vp``
        at row b) and ``taken`` are updated. False where a fresh cell's conditional value is
        not positive (the caller raises)."""
        n_worlds = here.shape[0]
        n_cells = flat.shape[1]
        m = targets.shape[1]
        var = np.empty((n_matrices, m))
        xs = np.empty((n_matrices, m, max(b, 1)))
        cross = np.empty(max(b, 1))
        gains = np.empty(m)
        fresh = np.empty(m, dtype=np.bool_)
        for e in range(n_worlds):
            for a in range(m):
                u = targets[here[e], a]
                fresh[a] = on_grid[here[e], a] and not taken[e, u]
                for q in range(n_matrices):
                    w = q * n_worlds + e
                    value = diag[w, u]
                    if b:
                        base = which[w] * n_cells
                        for r in range(b):
                            c = flat[base + pc[w, r], u] * (1.0 if pf[w, r] else 0.0)
                            dot = 0.0
                            for j in range(k):
                                dot += vp[w, r, j] * vt[w, u, j]
                            cross[r] = c - dot
                        total = 0.0
                        for r in range(b):
                            x = 0.0
                            for c2 in range(b):
                                x += linv[w, r, c2] * cross[c2]
                            xs[q, a, r] = x
                            total += x * x
                        value = value - total
                    var[q, a] = value
                if fresh[a]:
                    for q in range(n_matrices):
                        if not var[q, a] > 0:
                            return False
                    other = var[1, a] if n_matrices == 2 else lam[u]
                    gains[a] = 0.5 * np.log(var[0, a] * other)
                else:
                    gains[a] = 0.0
            best = -np.inf
            for a in range(m):
                if on_grid[here[e], a] and gains[a] > best:
                    best = gains[a]
            pick = 0
            for a in range(m):
                if on_grid[here[e], a] and gains[a] >= best - tie_tol:
                    pick = a
                    break
            u = targets[here[e], pick]
            new = fresh[pick]
            for q in range(n_matrices):
                w = q * n_worlds + e
                s = np.sqrt(var[q, pick] if new else 1.0)
                for c2 in range(b):
                    acc = 0.0
                    for r in range(b):
                        xf = xs[q, pick, r] if new else 0.0
                        acc += xf * linv[w, r, c2]
                    linv[w, b, c2] = -acc / s
                linv[w, b, b] = 1.0 / s
                for j in range(k):
                    vp[w, b, j] = vt[w, u, j] if new else 0.0
                pc[w, b] = u
                pf[w, b] = new
            if new:
                taken[e, u] = True
            out_cell[e] = u
            out_reward[e] = gains[pick]
        return True

else:  # pragma: no cover
    gather = finish = flush = greedy = plan_finish = columns = block = None
