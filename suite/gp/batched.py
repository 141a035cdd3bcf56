"""Exact conditioning for E worlds at once on a small (dense) grid, one timestep per call.

The same mathematics as ``IncrementalConditioner`` (see there), vectorised over worlds: each world
keeps V[j, u] = (L⁻¹ M_S,u)_j for every cell u (all rows tracked) and gains exactly one column per
robot per timestep. A robot whose move earns nothing (off the grid, a revisit, or a cell another
robot took earlier in the timestep) gets a zero column, so every world has the same number of
columns and all worlds go through the same batched products and factorisations.
"""

from __future__ import annotations

import numpy as np

from suite.gp.conditioning import ConditioningError, flush_tiny
from suite.gp.prior import GridPrior


def singular(where: str, describe: str) -> ConditioningError:
    """The error of a non-positive conditional variance in ``where``, naming the prior's
    parameters (``describe``) and what to change."""
    return ConditioningError(
        f"conditional variance is not positive in {where}: the prior is numerically "
        f"singular ({describe}); increase nugget or reduce lengthscale"
    )


def factor_block(
    block: np.ndarray, fresh: np.ndarray, where: str, describe: str
) -> tuple[np.ndarray, np.ndarray]:
    """Cholesky factors of a stack of conditional blocks (W, n, n) and their squared diagonals,
    the variance of each cell given the cells before it. A cell that earns nothing (not
    ``fresh``) becomes a unit row and column, so every world factorises the same shape; a
    non-positive variance raises ``ConditioningError`` naming ``where`` and the prior's
    parameters (``describe``)."""
    idx = np.arange(block.shape[1])
    if not fresh.all():
        block = np.where(fresh[:, :, None] & fresh[:, None, :], block, 0.0)
        block[:, idx, idx] = np.where(fresh, block[:, idx, idx], 1.0)
    try:
        chol = np.linalg.cholesky(block)
        values = chol[:, idx, idx] ** 2
        ok = bool(np.all(values > 0))
    except np.linalg.LinAlgError:
        ok = False
    if not ok:
        raise singular(where, describe)
    return chol, values


class BatchedConditioner:
    """c_u(S_e) for every cell u of every world e, with S_e growing by one block per call.

    :param matrix: the dense prior matrix M (N × N): Σ or Λ.
    :param n_worlds: E.
    :param capacity: columns per world (robots × (budget + 1)).
    :param describe: the prior's parameters, for error messages.
    """

    def __init__(self, matrix: np.ndarray, n_worlds: int, capacity: int, describe: str) -> None:
        self.matrix = matrix
        self.n_worlds = n_worlds
        self.n_cells = matrix.shape[0]
        self.capacity = capacity
        self._describe = describe
        self._v = np.zeros((n_worlds, capacity, self.n_cells))
        self._worlds = np.arange(n_worlds)
        self._columns = np.arange(max(capacity, self.n_cells))
        self.reset()

    def reset(self) -> None:
        self.k = 0
        self.diag = np.broadcast_to(np.diag(self.matrix), (self.n_worlds, self.n_cells)).copy()
        self.conditioned = np.zeros((self.n_worlds, self.n_cells), dtype=bool)

    def push(self, cells: np.ndarray, fresh: np.ndarray) -> np.ndarray:
        """Condition world e on ``cells[e, i]`` where ``fresh[e, i]``, in order i; returns
        c(S_e ∪ earlier fresh cells of the block) for each (e, i) (1.0 where not fresh)."""
        e, n = cells.shape
        k = self.k
        if k + n > self.capacity:
            raise RuntimeError(f"batched conditioner capacity {self.capacity} exceeded")
        rows_e = self._worlds[:e, None, None]  # (E, 1, 1) world index, for gathers
        g = self.matrix[cells]  # (E, n, N): rows M[c, :], the columns of a symmetric M
        if not fresh.all():
            g *= fresh[:, :, None]
        if k:
            vb = self._v[rows_e, self._columns[None, None, :k], cells[:, :, None]]  # (E, n, k)
            if not fresh.all():
                vb *= fresh[:, :, None]
            g -= vb @ self._v[:, :k, :]  # (E, n, N)
        block = g[rows_e, self._columns[None, :n, None], cells[:, None, :]]  # (E, n, n)
        chol, values = factor_block(block, fresh, "a batched step", self._describe)
        new = flush_tiny(np.linalg.inv(chol) @ g)  # (E, n, N) = L⁻¹ G (contiguous: BLAS)
        new *= ~self.conditioned[:, None, :]  # rows of conditioned cells stay [L, 0]
        # the block's own rows are exactly the factor used for this step's values
        ee, ii = np.nonzero(fresh)
        new[ee, :, cells[ee, ii]] = chol[ee, ii, :]
        self._v[:, k : k + n, :] = new
        self.k = k + n
        self.diag -= np.einsum("ejn,ejn->en", new, new)
        self.conditioned[ee, cells[ee, ii]] = True
        self.diag[self.conditioned] = 0.0
        return np.where(fresh, values, 1.0)

    def take(self, worlds: np.ndarray) -> BatchedConditioner:
        """A new conditioner whose world j is a copy of this one's world ``worlds[j]`` (a world
        may be taken several times), conditioned on the same cells; this one is unchanged."""
        worlds = np.asarray(worlds, dtype=np.intp)
        new = object.__new__(BatchedConditioner)
        new.__dict__.update(self.__dict__)
        new.n_worlds = len(worlds)
        new._v = self._v[worlds]
        new._worlds = np.arange(len(worlds))
        new.diag = self.diag[worlds]
        new.conditioned = self.conditioned[worlds]
        return new


class BatchedInformationState:
    """``InformationState`` for E worlds of a dense grid, a whole timestep per call.

    :param prior: a prior with its dense matrices (``n_cells ≤ DENSE_CELLS``).
    :param reward: ``mi_gain`` or ``eq4`` (``diag`` needs a full posterior after every visit).
    :param n_worlds: E.
    :param capacity: columns per world (robots × (budget + 1)).
    """

    def __init__(self, prior: GridPrior, reward: str, n_worlds: int, capacity: int) -> None:
        if reward not in ("mi_gain", "eq4"):
            raise ValueError(f"batched conditioning supports reward mi_gain or eq4, got {reward!r}")
        self.prior = prior
        self.reward = reward
        self.n_worlds = n_worlds
        describe = f"lengthscale={prior.lengthscale}, nugget={prior.nugget}"
        self.covariance = BatchedConditioner(prior.covariance(), n_worlds, capacity, describe)
        self.precision = (
            BatchedConditioner(prior.precision(), n_worlds, capacity, describe)
            if reward == "mi_gain"
            else None
        )

    def take(self, worlds: np.ndarray) -> BatchedInformationState:
        """A new state whose world j is a copy of this one's world ``worlds[j]``
        (``BatchedConditioner.take``): the worlds a planner advances from the same state."""
        new = object.__new__(BatchedInformationState)
        new.__dict__.update(self.__dict__)
        new.n_worlds = len(worlds)
        new.covariance = self.covariance.take(worlds)
        new.precision = None if self.precision is None else self.precision.take(worlds)
        return new

    @property
    def visited(self) -> np.ndarray:
        """(E, N) visited masks."""
        return self.covariance.conditioned

    def reset(self, start_cells: np.ndarray) -> None:
        """start_cells (E, n), distinct within each world; they earn nothing."""
        self.covariance.reset()
        if self.precision is not None:
            self.precision.reset()
        self.visit(start_cells, np.ones(start_cells.shape, dtype=bool))

    def visit(self, cells: np.ndarray, on_grid: np.ndarray) -> np.ndarray:
        """Robots move to ``cells`` (E, n) in index order (``on_grid`` False: no move); rewards."""
        e, n = cells.shape
        safe = np.where(on_grid, cells, 0)
        fresh = on_grid & ~np.take_along_axis(self.visited, safe, axis=1)
        # a cell taken by an earlier robot in this timestep is a revisit for the later ones
        same = (safe[:, :, None] == safe[:, None, :]) & fresh[:, None, :]
        earlier = np.tril(np.ones((n, n), dtype=bool), k=-1)
        fresh &= ~np.any(same & earlier[None], axis=2)
        var = self.covariance.push(safe, fresh)
        if self.precision is not None:
            lam = self.precision.push(safe, fresh)
        else:
            lam = self.prior.precision_diag[safe]
        return np.where(fresh, 0.5 * np.log(var * lam), 0.0)

    def gains(self, cells: np.ndarray, on_grid: np.ndarray) -> np.ndarray:
        """The reward each of ``cells`` (E, ...) would earn if visited next, given each world's
        visits (0 where ``on_grid`` is False or the cell is visited): ``InformationState.gains``
        from the tracked diagonals."""
        worlds = np.arange(self.n_worlds).reshape((-1,) + (1,) * (cells.ndim - 1))
        safe = np.where(on_grid, cells, 0)
        fresh = on_grid & ~self.visited[worlds, safe]
        var = self.covariance.diag[worlds, safe]
        if self.precision is not None:
            lam = self.precision.diag[worlds, safe]
        else:
            lam = self.prior.precision_diag[safe]
        out = np.zeros(cells.shape)
        out[fresh] = 0.5 * np.log(var[fresh] * lam[fresh])
        return out

    def posterior_variance(self) -> np.ndarray:
        """(E, N) posterior variances (0 on visited cells)."""
        return self.covariance.diag


class PlanConditioner:
    """``BatchedConditioner``'s mathematics for a lookahead: E copies of one world, the current
    timestep planned robot by robot, for K matrices at once (Σ and Λ for ``mi_gain``, Σ alone for
    ``eq4``): K·E stacked worlds go through every product together.

    It starts from the world's state S already folded into each matrix, M_S = M − M_·S M_SS⁻¹ M_S·
    (``PlanStart``), so that the rows it keeps, V, cover only the cells placed by the plan: a
    completion that adds k cells reads k rows, not |S| + k. V is stored cells first, (K·E, N, k),
    so that a query gathers contiguous rows. On top of V it keeps a *pending* block P of the cells
    placed so far in the timestep: their whitened rows V[:, P], the inverse of the Cholesky factor
    L_P of the conditional matrix C_PP = (M_S)_PP − V[:, P]ᵀ V[:, P], and which of them are fresh.
    A query at m cells u costs O(|P| · k · m) per world instead of the O(k · N) a full update
    costs:

        c_u(S ∪ P) = c_u(S) − ‖L_P⁻¹ C_P,u‖²,   C_P,u = (M_S)_P,u − V[:, P]ᵀ V[:, u].

    A cell that earns nothing joins P as a unit row (zero cross terms), as in
    ``BatchedConditioner.push``. ``end_timestep`` folds P into V with ``push``, one batched
    product for the whole block. Cells (E, ·) are the same for the K matrices; every answer is
    (K·E, ·), matrix by matrix.

    :param matrices: the K matrices M_S (K, N, N), each given the world's visits.
    :param diags: their diagonals c_u(S) (K, N) (0 on visited cells).
    :param n_worlds: E copies.
    :param capacity: columns to reserve (robot-steps the plan will place).
    :param describe: the prior's parameters, for error messages.
    """

    def __init__(
        self,
        matrices: np.ndarray,
        diags: np.ndarray,
        n_worlds: int,
        capacity: int,
        describe: str,
    ) -> None:
        self.matrices = matrices
        self.n_matrices = len(matrices)
        self.n_worlds = n_worlds
        self.n_cells = matrices.shape[1]
        self.capacity = max(int(capacity), 1)
        self._describe = describe
        w = self.n_matrices * n_worlds
        self._which = np.repeat(np.arange(self.n_matrices), n_worlds)  # matrix of each world
        self._rows = np.arange(w)
        self._vt = np.zeros((w, self.n_cells, self.capacity))
        self.k = 0
        self.diag = np.repeat(diags, n_worlds, axis=0)  # (K·E, N)
        self.begin_timestep(0)

    def _stack(self, a: np.ndarray) -> np.ndarray:
        """(E, ...) → (K·E, ...): the same cells for every matrix."""
        return a if self.n_matrices == 1 else np.concatenate([a] * self.n_matrices)

    def push(self, cells: np.ndarray, fresh: np.ndarray) -> np.ndarray:
        """``BatchedConditioner.push`` on the cells-first rows: condition world e on
        ``cells[e, i]`` where ``fresh[e, i]``; returns each one's c given S and the cells before
        it (1.0 where not fresh), (K·E, n). The rows of conditioned cells are left as they come
        out (never read again: a conditioned cell is never fresh)."""
        cells, fresh = self._stack(cells), self._stack(fresh)
        n = cells.shape[1]
        k = self.k
        if k + n > self.capacity:
            raise RuntimeError(f"batched conditioner capacity {self.capacity} exceeded")
        rows = self._rows[:, None]
        g = self.matrices[self._which[:, None], cells]  # (W, n, N): rows M_S[c, :]
        if k:
            g -= self._vt[rows, cells, :k] @ self._vt[:, :, :k].transpose(0, 2, 1)
        all_fresh = bool(fresh.all())
        if not all_fresh:
            g *= fresh[:, :, None]
        idx = np.arange(n)
        block = g[rows[:, :, None], idx[None, :, None], cells[:, None, :]]  # (W, n, n)
        chol, values = factor_block(block, fresh, "a lookahead", self._describe)
        new = flush_tiny(np.linalg.inv(chol) @ g)  # (W, n, N)
        self._vt[:, :, k : k + n] = new.transpose(0, 2, 1)
        self.k = k + n
        self.diag -= np.einsum("ejn,ejn->en", new, new)
        ww, ii = np.nonzero(fresh)
        self.diag[ww, cells[ww, ii]] = 0.0
        return np.where(fresh, values, 1.0)

    def begin_timestep(self, n_robots: int) -> None:
        """Start planning a timestep of ``n_robots`` placements."""
        w = len(self._rows)
        self.b = 0
        self._pc = np.zeros((w, n_robots), dtype=np.intp)  # pending cells
        self._pf = np.zeros((w, n_robots), dtype=bool)  # ... and whether each is fresh
        self._linv = np.zeros((w, n_robots, n_robots))  # L_P⁻¹
        self._vp = np.zeros((w, n_robots, self.capacity))  # V[:, P]ᵀ (0 for non-fresh)

    def query(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """c_u(S ∪ P) at ``cells`` (E, m) not conditioned on, (K·E, m); also V[:, u] (K·E, k, m)
        and L_P⁻¹ C_P,u (K·E, |P|, m) (None while P is empty), which ``add`` takes for the chosen
        cell."""
        cells = self._stack(cells)
        k, b = self.k, self.b
        rows = self._rows[:, None]
        vq = self._vt[rows, cells, :k].transpose(0, 2, 1)  # (W, k, m)
        var = self.diag[rows, cells]
        if not b:
            return var, vq, None
        which = self._which[:, None, None]
        cross = self.matrices[which, self._pc[:, :b, None], cells[:, None, :]]  # (W, b, m)
        cross = cross * self._pf[:, :b, None]
        if k:
            cross -= self._vp[:, :b, :k] @ vq
        x = self._linv[:, :b, :b] @ cross
        return var - np.einsum("ebm,ebm->em", x, x), vq, x

    def add(
        self,
        cells: np.ndarray,
        fresh: np.ndarray,
        var: np.ndarray,
        vq: np.ndarray,
        x: np.ndarray | None,
    ) -> None:
        """Place one more cell per world: ``cells`` and ``fresh`` (E,); ``var`` (K·E,), ``vq``
        (K·E, k) and ``x`` (K·E, |P|) are the chosen column of ``query``'s answer."""
        cells, fresh = self._stack(cells), self._stack(fresh)
        b, k = self.b, self.k
        s = np.sqrt(np.where(fresh, var, 1.0))
        if b:
            assert x is not None
            xf = x * fresh[:, None]
            self._linv[:, b, :b] = -np.einsum("eb,ebc->ec", xf, self._linv[:, :b, :b]) / s[:, None]
        self._linv[:, b, b] = 1.0 / s
        self._vp[:, b, :k] = vq * fresh[:, None]
        self._pc[:, b] = cells
        self._pf[:, b] = fresh
        self.b = b + 1

    def end_timestep(self) -> None:
        """Fold the pending block into the committed rows (``push``)."""
        e = self.n_worlds
        if self.b:
            self.push(self._pc[:e, : self.b], self._pf[:e, : self.b])
        self.b = 0


class PlanStart:
    """One world of a ``BatchedInformationState`` as a lookahead's starting point: each
    conditioner's matrix given the world's visits, M_S = M − VᵀV (V its whitened rows: the
    Schur complement of M_SS, exactly 0 in the rows and columns of S), computed once and shared by
    every ``BatchedPlan`` made from it.

    :param base: the state.
    :param world: which of its worlds.
    """

    def __init__(self, base: BatchedInformationState, world: int = 0) -> None:
        self.prior, self.reward = base.prior, base.reward
        self.visited = base.visited[world].copy()
        matrices, diags = [], []
        for cond in (base.covariance, base.precision):
            if cond is None:
                continue
            v = cond._v[world, : cond.k]
            matrix = cond.matrix - v.T @ v
            matrix[self.visited] = 0.0
            matrix[:, self.visited] = 0.0
            matrices.append(matrix)
            diags.append(cond.diag[world])
        self.matrices = np.stack(matrices)  # Σ given S, then Λ given S for mi_gain
        self.diags = np.stack(diags)
        self.describe = base.covariance._describe


class BatchedPlan:
    """E copies of one world, planned a timestep at a time, robot by robot: ``gains`` of
    candidate cells given the visits so far (this timestep's included), ``place`` one of them,
    ``end_timestep`` to commit the timestep. The rewards are those of ``InformationState``
    (``mi_gain`` or ``eq4``), exact: a cell visited or taken earlier in the timestep earns 0.

    :param start: the world (a ``PlanStart``).
    :param n_worlds: E copies.
    :param capacity: how many robot-steps will be planned (columns to reserve).
    """

    def __init__(self, start: PlanStart, n_worlds: int, capacity: int) -> None:
        self.prior = start.prior
        self.reward = start.reward
        self.n_worlds = n_worlds
        self.conditioner = PlanConditioner(
            start.matrices, start.diags, n_worlds, capacity, start.describe
        )
        self._visited = np.broadcast_to(start.visited, (n_worlds, len(start.visited))).copy()
        self._query: tuple | None = None
        self._taken = self._visited.copy()  # visited, or placed in this timestep

    def begin_timestep(self, n_robots: int) -> None:
        """Start a timestep of ``n_robots`` placements (in index order)."""
        self.conditioner.begin_timestep(n_robots)
        self._taken = self._visited.copy()

    def gains(self, cells: np.ndarray, on_grid: np.ndarray) -> np.ndarray:
        """The reward of each of ``cells`` (E, m) (0 where ``on_grid`` is False, visited, or
        taken earlier in this timestep)."""
        e = self.n_worlds
        safe = np.where(on_grid, cells, 0)
        fresh = on_grid & ~self._taken[np.arange(e)[:, None], safe]
        var, vq, x = self.conditioner.query(safe)
        if self.conditioner.n_matrices == 2:
            ok = np.all((var > 0) | ~np.concatenate([fresh, fresh]))
            product = var[:e] * var[e:]
        else:
            ok = np.all((var > 0) | ~fresh)
            product = var * self.prior.precision_diag[safe]
        if not ok:
            raise singular("a lookahead", self.conditioner._describe)
        gains = np.zeros(cells.shape)
        gains[fresh] = 0.5 * np.log(product[fresh])
        self._query = (safe, fresh, gains, var, vq, x)
        return gains

    def place(self, index: np.ndarray) -> np.ndarray:
        """Place, in every world e, the cell ``index[e]`` of the last ``gains`` query; returns
        each world's reward."""
        assert self._query is not None, "place() needs a gains() query first"
        safe, fresh, gains, var, vq, x = self._query
        e = np.arange(self.n_worlds)
        cells, new = safe[e, index], fresh[e, index]
        w = np.arange(len(var))
        wi = np.tile(index, self.conditioner.n_matrices)
        self.conditioner.add(
            cells, new, var[w, wi], vq[w, :, wi], None if x is None else x[w, :, wi]
        )
        self._taken[e, cells] |= new
        self._query = None
        return gains[e, index]

    def end_timestep(self) -> None:
        """Commit the timestep's placements."""
        self.conditioner.end_timestep()
        self._visited = self._taken.copy()
