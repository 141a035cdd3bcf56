"""Exact incremental conditioning of a positive-definite matrix on a growing set of cells.

For a positive-definite M (N × N) and a conditioning set S, the conditional diagonal is

    c_u(S) = M_uu − M_uS M_SS⁻¹ M_Su.

With M = Σ this is the posterior variance σ²_{u|S}; with M = Λ = Σ⁻¹ and S the visited set V,
c_u(V) = [(Σ_UU)⁻¹]_uu for u in U = all \\ V (the Schur complement of Λ_VV in Λ is (Σ_UU)⁻¹), i.e.
the precision of the unvisited block, so Var(u | U \\ {u}) = 1 / c_u(V).

The conditioner keeps L, the Cholesky factor of M_SS (cells in the order they joined S), and for
*tracked* cells u the row W[u] = L⁻¹ M_Su, so that c_u(S) = M_uu − ‖W[u]‖². A cell's row is
computed the first time it is asked about (one triangular solve) and kept up to date from then on;
asking for the whole map tracks every cell. Cells join S in two stages: ``push`` appends a cell
to a small *pending* block P, keeping the Cholesky factor L_P of the conditional matrix
C_PP = M_PP − W[P] W[P]ᵀ, so that queries given S ∪ P are exact at O(|S|·|P|) a cell and can be
rolled back; ``flush`` appends P to L and updates the tracked rows with one matrix product
instead of |P| matrix-vector products. Nothing is clamped: a non-positive conditional variance
raises ``ConditioningError``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.linalg.blas import dtrsm

from suite.gp import compiled

#: Magnitudes below this are stored as 0. They lie 80 orders of magnitude below float64's
#: resolution of a unit diagonal, so no result changes, and products of stored values then never
#: fall into subnormal arithmetic, which runs ~100× slower in x86 BLAS kernels.
TINY = 1e-100


def flush_tiny(a: np.ndarray) -> np.ndarray:
    """Set entries of magnitude below ``TINY`` to 0, in place; returns ``a`` (one compiled sweep
    where ``suite.gp.compiled`` is enabled and ``a`` is contiguous)."""
    if compiled.ENABLED and a.flags.c_contiguous:
        compiled.flush(a.reshape(-1), TINY)
        return a
    a[np.abs(a) < TINY] = 0.0
    return a


class ConditioningError(FloatingPointError):
    """A conditional variance came out non-positive: the prior is numerically singular."""


class IncrementalConditioner:
    """Conditional diagonal of M given a growing set, with a pending block and rollback.

    :param columns: function returning the columns ``M[:, cells]`` as an ``(N, len(cells))`` array.
    :param diag: the prior diagonal ``M_uu`` (length N).
    :param capacity: the largest number of cells that will ever be conditioned on.
    :param describe: text naming the prior's parameters, for error messages.
    :param quantity: what the conditional diagonal is, for error messages.
    :param track_all_below: track every cell from the start when N is at most this (small grids:
        updating all rows is cheaper than deciding which rows to update).
    """

    def __init__(
        self,
        columns: Callable[[np.ndarray], np.ndarray],
        diag: np.ndarray,
        capacity: int,
        describe: str = "",
        quantity: str = "conditional variance",
        track_all_below: int = 1024,
    ) -> None:
        self._track_all_below = track_all_below
        self._quantity = quantity
        self._columns = columns
        self._prior_diag = np.asarray(diag, dtype=np.float64)
        self.n_cells = len(self._prior_diag)
        self.capacity = int(capacity)
        self._describe = describe
        self._w = np.zeros((self.n_cells, self.capacity))  # rows W[u] of tracked cells
        self._chol = np.zeros((self.capacity, self.capacity))  # L, Cholesky factor of M_SS
        self._pending_cols = np.empty((self.n_cells, self.capacity))  # M[:, P]
        self._pending_chol = np.zeros((self.capacity, self.capacity))  # L_P
        self.reset()

    def reset(self) -> None:
        """Forget every conditioning cell."""
        self.cells: list[int] = []  # committed S, in order
        self.pending: list[int] = []  # P, in order
        self._diag = self._prior_diag.copy()  # c_u(S), valid on tracked cells
        self._in_s = np.zeros(self.n_cells, dtype=bool)
        # with nothing conditioned on, every row W[u] is empty: tracking all is free
        self._all_tracked = self.n_cells <= self._track_all_below
        self._tracked = np.full(self.n_cells, self._all_tracked)
        self._version = 0  # bumped whenever S or P changes
        self._whitened: tuple[int, np.ndarray, np.ndarray] | None = None
        self._column_cache: dict[int, np.ndarray] = {}

    @property
    def size(self) -> int:
        """|S| + |P|."""
        return len(self.cells) + len(self.pending)

    # ------------------------------------------------------------------------- tracked rows
    def _track(self, cells: np.ndarray) -> None:
        """Compute W[u] = L⁻¹ M_Su (and c_u(S)) for cells not tracked yet."""
        if self._all_tracked:
            return
        new = cells[~self._tracked[cells]]
        if len(new) == 0:
            return
        new = np.unique(new)
        k = len(self.cells)
        if k:
            s = np.asarray(self.cells, dtype=np.intp)
            cols = self._columns(new)
            self._column_cache.update(zip(new.tolist(), cols.T))  # reused by push
            rows = flush_tiny(dtrsm(1.0, self._chol[:k, :k], cols[s], lower=1))
            self._w[new, :k] = rows.T
            self._diag[new] = self._prior_diag[new] - np.einsum("ij,ij->j", rows, rows)
            self._diag[new[self._in_s[new]]] = 0.0
        self._tracked[new] = True

    def track(self, cells: np.ndarray) -> None:
        """Track ``cells`` now, in one batched triangular solve (an optional speed-up)."""
        self._track(np.asarray(cells, dtype=np.intp))

    def track_all(self) -> None:
        """Track every cell (needed for whole maps and full conditional columns)."""
        if not self._all_tracked:
            self._track(np.arange(self.n_cells))
            self._all_tracked = True

    # ----------------------------------------------------------------------------- queries
    def _cross(self, cells: np.ndarray) -> np.ndarray:
        """L_P⁻¹ C_P,cells: the pending block's whitened cross-covariance, (|P|, len(cells))."""
        k, b = len(self.cells), len(self.pending)
        cross = self._pending_cols[cells, :b].T
        if k:
            p = np.asarray(self.pending, dtype=np.intp)
            cross = cross - self._w[p, :k] @ self._w[cells, :k].T
        return dtrsm(1.0, self._pending_chol[:b, :b], cross, lower=1)

    def conditional(self, cells: np.ndarray) -> np.ndarray:
        """c_u(S ∪ P) for cells not yet conditioned on (the caller keeps the visited mask)."""
        cells = np.asarray(cells, dtype=np.intp)
        self._track(cells)
        out = self._diag[cells]
        if self.pending:
            cross = self._cross(cells)
            out = out - np.einsum("ij,ij->j", cross, cross)
        return out

    def conditional_column(self, cell: int) -> np.ndarray:
        """Column M[:, cell] − M[:, S∪P] M_{S∪P}⁻¹ M[S∪P, cell] over all N cells."""
        self.track_all()
        k = len(self.cells)
        col = self._columns(np.array([cell]))[:, 0] - self._w[:, :k] @ self._w[cell, :k]
        if self.pending:
            rows, whitened = self._whitened_pending()
            col[rows] -= whitened @ whitened[np.searchsorted(rows, cell)]
        return col

    def conditional_diag(self) -> np.ndarray:
        """c_u(S ∪ P) for every cell (tracks every cell; the pending block stays pending, so a
        lookahead can read it and still roll back)."""
        self.track_all()
        if not self.pending:
            return self._diag
        cross = self._cross(np.arange(self.n_cells))
        out = self._diag - np.einsum("ij,ij->j", cross, cross)
        out[np.asarray(self.pending, dtype=np.intp)] = 0.0
        out[self._in_s] = 0.0  # conditioned-on cells stay exactly 0, not −1e-50
        return out

    def _whitened_pending(self) -> tuple[np.ndarray, np.ndarray]:
        """Tracked rows R and (M[R, P] − W[R] W[P]ᵀ) L_P⁻ᵀ, cached until S or P changes."""
        if self._whitened is None or self._whitened[0] != self._version:
            k, b = len(self.cells), len(self.pending)
            p = np.asarray(self.pending, dtype=np.intp)
            rows = np.flatnonzero(self._tracked & ~self._in_s)  # rows of S stay [L, 0]
            g = self._pending_cols[rows, :b]
            if k:
                g = g - self._w[rows, :k] @ self._w[p, :k].T
            whitened = dtrsm(1.0, self._pending_chol[:b, :b], g, side=1, lower=1, trans_a=1)
            flush_tiny(whitened)
            self._whitened = (self._version, rows, whitened)
        return self._whitened[1], self._whitened[2]

    # ----------------------------------------------------------------------------- updates
    def push(self, cell: int) -> float:
        """Condition on one more cell; returns its c(S ∪ P) before the push."""
        return float(self.push_block(np.array([cell]))[0])

    def push_block(self, cells: np.ndarray) -> np.ndarray:
        """Condition on distinct new cells in order; returns each one's c(S ∪ P ∪ earlier ones).

        One Cholesky factorisation of the block's conditional matrix gives all of them: the i-th
        squared diagonal entry of chol(C_BB) is the variance of cell i given the cells before it.
        """
        cells = np.asarray(cells, dtype=np.intp)
        m, b, k = len(cells), len(self.pending), len(self.cells)
        if self.size + m > self.capacity:
            raise RuntimeError(f"conditioner capacity {self.capacity} exceeded")
        self._track(cells)
        cols = self._prior_columns(cells)
        block = cols[cells]
        if k:
            block = block - self._w[cells, :k] @ self._w[cells, :k].T
        if b:
            cross = flush_tiny(self._cross(cells))  # (b, m)
            block = block - cross.T @ cross
            self._pending_chol[b : b + m, :b] = cross.T
        try:
            chol = np.linalg.cholesky(block)
            values = np.diag(chol) ** 2
            ok = bool(np.all(values > 0.0))
        except np.linalg.LinAlgError:
            ok = False
        if not ok:
            raise ConditioningError(
                f"{self._quantity} is not positive at one of cells {cells.tolist()}: the prior is "
                f"numerically singular ({self._describe}); increase nugget or reduce lengthscale"
            )
        self._pending_chol[b : b + m, b : b + m] = flush_tiny(chol)
        self._pending_cols[:, b : b + m] = cols
        self.pending.extend(cells.tolist())
        self._version += 1
        return values

    def _prior_columns(self, cells: np.ndarray) -> np.ndarray:
        """M[:, cells], reusing the columns that tracking just computed."""
        cached = [self._column_cache.pop(c, None) for c in cells.tolist()]
        missing = [i for i, col in enumerate(cached) if col is None]
        if len(missing) == len(cells):
            return self._columns(cells)
        out = np.empty((self.n_cells, len(cells)))
        if missing:
            out[:, missing] = self._columns(cells[missing])
        for i, col in enumerate(cached):
            if col is not None:
                out[:, i] = col
        return out

    def truncate(self, n_pending: int) -> None:
        """Roll the pending block back to its first ``n_pending`` cells."""
        if n_pending < len(self.pending):
            del self.pending[n_pending:]
            self._version += 1

    def flush(self) -> None:
        """Move the pending block into S: L gains |P| rows, tracked rows |P| columns."""
        b = len(self.pending)
        if not b:
            return
        k = len(self.cells)
        p = np.asarray(self.pending, dtype=np.intp)
        rows, whitened = self._whitened_pending()
        self._w[rows, k : k + b] = whitened
        self._diag[rows] -= np.einsum("ij,ij->i", whitened, whitened)
        # rows of S ∪ P are [L, 0]: exactly the factor used for the pending queries
        chol_p = np.tril(self._pending_chol[:b, :b])
        self._chol[k : k + b, :k] = self._w[p, :k]
        self._chol[k : k + b, k : k + b] = chol_p
        self._w[p, k : k + b] = chol_p
        if k:
            s = np.asarray(self.cells, dtype=np.intp)
            self._w[s, k : k + b] = 0.0
        self._in_s[p] = True
        self._diag[self._in_s] = 0.0  # conditioning on a cell leaves nothing of it
        self.cells.extend(self.pending)
        self.pending = []
        self._column_cache.clear()
        self._version += 1
