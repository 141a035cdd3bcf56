"""Exact conditioning for E worlds at once on a small (dense) grid, one timestep per call.

The same mathematics as ``IncrementalConditioner`` (see there), vectorised over worlds: each world
keeps V[j, u] = (L⁻¹ M_S,u)_j for every cell u (all rows tracked) and gains exactly one column per
robot per timestep. A robot whose move earns nothing (off the grid, a revisit, or a cell another
robot took earlier in the timestep) gets a zero column, so every world has the same number of
columns and all worlds go through the same batched products and factorisations.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from suite.gp import compiled
from suite.gp.conditioning import TINY, ConditioningError, flush_tiny
from suite.gp.prior import GridPrior

#: while a list (``suite.bench.roofline.products``), every batched product of the conditioners
#: appends its shape (worlds, rows, inner, columns): the bench counts their flops and times a
#: product of each shape beside them
PRODUCTS: list[tuple[int, int, int, int]] | None = None


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` of two stacks of matrices (…, r, i) @ (…, i, c), its shape logged in
    ``PRODUCTS`` while the bench counts."""
    if PRODUCTS is not None:
        PRODUCTS.append((int(np.prod(a.shape[:-2])), a.shape[-2], a.shape[-1], b.shape[-1]))
    return a @ b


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


def scratch(
    workspace: dict[str, np.ndarray] | None, name: str, shape: tuple[int, ...]
) -> np.ndarray:
    """An uninitialised array of ``shape``: a view of ``workspace[name]`` (grown when too small),
    so that a planner making one plan after another touches the same memory instead of faulting
    in fresh pages for every plan (None: a new array)."""
    size = int(np.prod(shape))
    if workspace is None:
        return np.empty(shape)
    buffer = workspace.get(name)
    if buffer is None or buffer.size < size:
        buffer = workspace[name] = np.empty(size)
    return buffer[:size].reshape(shape)


class BatchedConditioner:
    """c_u(S_e) for every cell u of every world e, with S_e growing by one block per call, for K
    matrices at once (Σ and Λ for ``mi_gain``): the K·E stacked worlds go through every product,
    factorisation and update together, matrix-major (all E worlds of the first matrix, then of
    the second), each world's arithmetic exactly what it would be alone.

    :param matrices: the dense prior matrices (K, N, N) (or one, N × N): Σ, or Σ and Λ.
    :param n_worlds: E.
    :param capacity: columns per world (robots × (budget + 1)).
    :param describe: the prior's parameters, for error messages.
    """

    def __init__(self, matrices: np.ndarray, n_worlds: int, capacity: int, describe: str) -> None:
        matrices = matrices[None] if matrices.ndim == 2 else matrices
        self.matrices = matrices
        self.n_matrices = len(matrices)
        self.n_worlds = n_worlds
        self.n_cells = matrices.shape[1]
        self.capacity = capacity
        self._describe = describe
        w = self.n_matrices * n_worlds
        self._which = np.repeat(np.arange(self.n_matrices), n_worlds)  # matrix of each world
        self._flat = matrices.reshape(-1, self.n_cells)  # (K·N, N): the matrices' rows
        self._v = np.zeros((w, capacity, self.n_cells))
        self._columns = np.arange(max(capacity, self.n_cells))
        self.reset()

    @property
    def matrix(self) -> np.ndarray:
        """The first matrix (N × N)."""
        return self.matrices[0]

    def reset(self) -> None:
        self.k = 0
        diags = np.diagonal(self.matrices, axis1=1, axis2=2)  # (K, N)
        self.diag = np.repeat(diags, self.n_worlds, axis=0)  # (K·E, N)
        self.conditioned = np.zeros((self.n_worlds, self.n_cells), dtype=bool)

    def _stack(self, a: np.ndarray) -> np.ndarray:
        """(E, ...) → (K·E, ...): the same cells for every matrix."""
        return a if self.n_matrices == 1 else np.concatenate([a] * self.n_matrices)

    def push(self, cells: np.ndarray, fresh: np.ndarray) -> np.ndarray:
        """Condition world e on ``cells[e, i]`` where ``fresh[e, i]``, in order i; returns
        c(S_e ∪ earlier fresh cells of the block) for each (e, i) (1.0 where not fresh), (K·E, n)
        matrix by matrix."""
        e, n = cells.shape
        k = self.k
        if k + n > self.capacity:
            raise RuntimeError(f"batched conditioner capacity {self.capacity} exceeded")
        cells, fresh = self._stack(cells), self._stack(fresh)
        w = len(cells)
        rows = np.arange(w)[:, None, None]  # world index, for gathers
        flat_rows = self._which[:, None] * self.n_cells + cells
        if compiled.ENABLED:  # the same passes as below, each in one sweep (suite.gp.compiled)
            g = np.empty((w, n, self.n_cells))
            vb = np.empty((w, n, k))
            compiled.gather(self._flat, flat_rows, cells, fresh, self._v, k, g, vb)
            if k:
                g -= matmul(vb, self._v[:, :k, :])  # (W, n, N)
            block = g[rows, self._columns[None, :n, None], cells[:, None, :]]  # (W, n, n)
            chol, values = factor_block(block, fresh, "a batched step", self._describe)
            new = matmul(np.linalg.inv(chol), g)  # (W, n, N) = L⁻¹ G
            compiled.finish(new, chol, cells, fresh, self.conditioned, TINY, self._v, k, self.diag)
        else:
            new, chol, values = self._rows_numpy(cells, fresh, flat_rows, rows)
            self.diag -= np.einsum("ejn,ejn->en", new, new)
            ee, jj = np.nonzero(fresh[:e])
            self.conditioned[ee, cells[ee, jj]] = True
            self.diag.reshape(self.n_matrices, e, -1)[:, self.conditioned] = 0.0
        self.k = k + n
        return np.where(fresh, values, 1.0)

    def _rows_numpy(
        self, cells: np.ndarray, fresh: np.ndarray, flat_rows: np.ndarray, rows: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``push``'s new rows, factor and values through numpy calls (the reference of the
        compiled passes): the rows are stored at columns k : k + n of V."""
        e, n, k = self.n_worlds, cells.shape[1], self.k
        all_fresh = bool(fresh.all())
        # (W, n, N): rows M[c, :] (the columns of a symmetric M), one take of whole rows
        g = np.take(self._flat, flat_rows, axis=0)
        if not all_fresh:
            g *= fresh[:, :, None]
        if k:
            vb = self._v[rows, self._columns[None, None, :k], cells[:, :, None]]  # (W, n, k)
            if not all_fresh:
                vb *= fresh[:, :, None]
            g -= matmul(vb, self._v[:, :k, :])  # (W, n, N)
        block = g[rows, self._columns[None, :n, None], cells[:, None, :]]  # (W, n, n)
        chol, values = factor_block(block, fresh, "a batched step", self._describe)
        new = flush_tiny(matmul(np.linalg.inv(chol), g))  # (W, n, N) = L⁻¹ G
        # rows of conditioned cells stay [L, 0]
        new.reshape(self.n_matrices, e, n, -1)[...] *= ~self.conditioned[None, :, None, :]
        # the block's own rows are exactly the factor used for this step's values
        ww, ii = np.nonzero(fresh)
        new[ww, :, cells[ww, ii]] = chol[ww, ii, :]
        self._v[:, k : k + n, :] = new
        return new, chol, values

    def part(self, m: int) -> ConditionerPart:
        """Matrix ``m``'s E worlds, read like a conditioner of that matrix alone."""
        return ConditionerPart(self, m)

    def take(self, worlds: np.ndarray) -> BatchedConditioner:
        """A new conditioner whose world j is a copy of this one's world ``worlds[j]`` (a world
        may be taken several times), conditioned on the same cells; this one is unchanged."""
        worlds = np.asarray(worlds, dtype=np.intp)
        stacked = (np.arange(self.n_matrices)[:, None] * self.n_worlds + worlds).reshape(-1)
        new = object.__new__(BatchedConditioner)
        new.__dict__.update(self.__dict__)
        new.n_worlds = len(worlds)
        new._which = np.repeat(np.arange(self.n_matrices), len(worlds))
        new._v = np.zeros((len(stacked),) + self._v.shape[1:])
        for j, w in enumerate(stacked.tolist()):  # one copy each, no temporary; rows ≥ k unread
            new._v[j, : self.k] = self._v[w, : self.k]
        new.diag = self.diag[stacked]
        new.conditioned = self.conditioned[worlds]
        return new


class ConditionerPart:
    """One matrix's worlds of a ``BatchedConditioner`` (views, never copies): ``matrix``, the
    whitened rows ``_v`` (E, capacity, N), ``k``, ``diag`` (E, N) and ``conditioned``."""

    def __init__(self, parent: BatchedConditioner, m: int) -> None:
        self._parent, self._m = parent, m
        self._describe = parent._describe

    @property
    def _slice(self) -> slice:
        e = self._parent.n_worlds
        return slice(self._m * e, (self._m + 1) * e)

    @property
    def matrix(self) -> np.ndarray:
        return self._parent.matrices[self._m]

    @property
    def _v(self) -> np.ndarray:
        return self._parent._v[self._slice]

    @property
    def k(self) -> int:
        return self._parent.k

    @property
    def diag(self) -> np.ndarray:
        return self._parent.diag[self._slice]

    @property
    def conditioned(self) -> np.ndarray:
        return self._parent.conditioned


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
        matrices = [prior.covariance()] + ([prior.precision()] if reward == "mi_gain" else [])
        self.conditioner = BatchedConditioner(np.stack(matrices), n_worlds, capacity, describe)

    @property
    def covariance(self) -> ConditionerPart:
        """Σ's worlds of the conditioner."""
        return self.conditioner.part(0)

    @property
    def precision(self) -> ConditionerPart | None:
        """Λ's worlds of the conditioner (None for ``eq4``)."""
        return self.conditioner.part(1) if self.conditioner.n_matrices == 2 else None

    def take(self, worlds: np.ndarray) -> BatchedInformationState:
        """A new state whose world j is a copy of this one's world ``worlds[j]``
        (``BatchedConditioner.take``): the worlds a planner advances from the same state."""
        new = object.__new__(BatchedInformationState)
        new.__dict__.update(self.__dict__)
        new.n_worlds = len(worlds)
        new.conditioner = self.conditioner.take(worlds)
        return new

    @property
    def visited(self) -> np.ndarray:
        """(E, N) visited masks."""
        return self.covariance.conditioned

    def reset(self, start_cells: np.ndarray) -> None:
        """start_cells (E, n), distinct within each world; they earn nothing."""
        self.conditioner.reset()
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
        values = self.conditioner.push(safe, fresh)  # (K·E, n)
        var = values[:e]
        lam = values[e:] if self.conditioner.n_matrices == 2 else self.prior.precision_diag[safe]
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
    completion that adds k cells reads k rows, not |S| + k. V is stored twice: cells first, (K·E, N, k),
    so that a query gathers contiguous rows, and rows first, (K·E, k, N), the contiguous operand of
    push's product (1.6× the rate of the transposed one, the same digits). On top of V it keeps a *pending* block P of the cells
    placed so far in the timestep: their whitened rows V[:, P], the inverse of the Cholesky factor
    L_P of the conditional matrix C_PP = (M_S)_PP − V[:, P]ᵀ V[:, P], and which of them are fresh.
    A query at m cells u costs O(|P| · k · m) per world instead of the O(k · N) a full update
    costs:

        c_u(S ∪ P) = c_u(S) − ‖L_P⁻¹ C_P,u‖²,   C_P,u = (M_S)_P,u − V[:, P]ᵀ V[:, u].

    A cell that earns nothing joins P as a unit row (zero cross terms), as in
    ``BatchedConditioner.push``. ``end_timestep`` folds P into V with ``push``, one batched
    product for the whole block. Cells (E, ·) are the same for the K matrices; every answer is
    (K·E, ·), matrix by matrix.

    The worlds may start from different states (the episodes of an evaluation planned together):
    ``matrices`` then holds S starts per matrix, (K, S, N, N), and ``owner`` (E,) says which start
    each world copies. Every product is still one batched call over the K·E worlds.

    :param matrices: the K matrices M_S (K, N, N), each given the world's visits, or (K, S, N, N)
        for S starting states.
    :param diags: their diagonals c_u(S) (K, N) (0 on visited cells), or (K, S, N).
    :param n_worlds: E copies.
    :param capacity: columns to reserve (robot-steps the plan will place).
    :param describe: the prior's parameters, for error messages.
    :param owner: (E,) the start each world copies (None: all the one start).
    :param workspace: buffers to reuse for the rows (``scratch``), shared by plans that are
        alive one at a time (None: new ones).
    """

    def __init__(
        self,
        matrices: np.ndarray,
        diags: np.ndarray,
        n_worlds: int,
        capacity: int,
        describe: str,
        owner: np.ndarray | None = None,
        workspace: dict[str, np.ndarray] | None = None,
    ) -> None:
        if matrices.ndim == 3:
            matrices, diags = matrices[:, None], diags[:, None]
        k, starts = matrices.shape[:2]
        owner = np.zeros(n_worlds, np.intp) if owner is None else np.asarray(owner, np.intp)
        self.matrices = matrices.reshape(k * starts, *matrices.shape[2:])  # start-major per matrix
        self.n_matrices = k
        self.n_worlds = n_worlds
        self.n_cells = matrices.shape[-1]
        self.capacity = max(int(capacity), 1)
        self._describe = describe
        w = k * n_worlds
        # the matrix of each of the K·E worlds (matrix-major: all E worlds of Σ, then of Λ)
        self._which = (np.arange(k)[:, None] * starts + owner[None, :]).reshape(-1)
        self._rows = np.arange(w)
        # V twice: cells first for the gathers of a query, rows first for push's product (a
        # contiguous operand, 1.6× the rate of the transposed one and the same digits)
        shape = (w, self.n_cells, self.capacity)
        self._vt = scratch(workspace, "vt", shape)  # only columns < k are ever read
        self._v = scratch(workspace, "v", (w, self.capacity, self.n_cells))
        self.k = 0
        self.diag = diags.reshape(k * starts, -1)[self._which]  # (K·E, N)
        self._flat = self.matrices.reshape(-1, self.n_cells)  # (K·S·N, N): the matrices' rows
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
        g = np.take(self._flat, self._which[:, None] * self.n_cells + cells, axis=0)  # M_S[c, :]
        if k:
            g -= matmul(self._vt[rows, cells, :k], self._v[:, :k, :])
        all_fresh = bool(fresh.all())
        if not all_fresh:
            g *= fresh[:, :, None]
        idx = np.arange(n)
        block = g[rows[:, :, None], idx[None, :, None], cells[:, None, :]]  # (W, n, n)
        chol, values = factor_block(block, fresh, "a lookahead", self._describe)
        new = flush_tiny(matmul(np.linalg.inv(chol), g))  # (W, n, N)
        if compiled.ENABLED:  # the passes below in one sweep
            compiled.plan_finish(new, self._vt, self._v, k, self.diag, cells, fresh)
        else:
            self._vt[:, :, k : k + n] = new.transpose(0, 2, 1)
            self._v[:, k : k + n] = new
            self.diag -= np.einsum("ejn,ejn->en", new, new)
            ww, ii = np.nonzero(fresh)
            self.diag[ww, cells[ww, ii]] = 0.0
        self.k = k + n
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
            cross -= matmul(self._vp[:, :b, :k], vq)
        x = matmul(self._linv[:, :b, :b], cross)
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
    """Worlds of a ``BatchedInformationState`` as a lookahead's starting points: each
    conditioner's matrix given the world's visits, M_S = M − VᵀV (V its whitened rows: the
    Schur complement of M_SS, exactly 0 in the rows and columns of S), computed once and shared by
    every ``BatchedPlan`` made from it.

    :param base: the state.
    :param world: which of its worlds (an index), or several (a sequence of S indices: the plan's
        worlds then say which of them each copies, ``BatchedPlan``'s ``owner``).
    """

    def __init__(
        self, base: BatchedInformationState, world: int | Sequence[int] | np.ndarray = 0
    ) -> None:
        self.prior, self.reward = base.prior, base.reward
        worlds = np.atleast_1d(np.asarray(world, dtype=np.intp))
        self.visited = base.visited[worlds].copy()  # (S, N)
        matrices, diags = [], []
        for cond in (base.covariance, base.precision):
            if cond is None:
                continue
            v = cond._v[worlds, : cond.k]  # (S, k, N)
            matrix = cond.matrix - matmul(v.transpose(0, 2, 1), v)
            hit = self.visited[:, :, None] | self.visited[:, None, :]
            matrix[hit] = 0.0
            matrices.append(matrix)
            diags.append(cond.diag[worlds])
        self.matrices = np.stack(matrices)  # (K, S, N, N): Σ given S, then Λ for mi_gain
        self.diags = np.stack(diags)  # (K, S, N)
        self.describe = base.covariance._describe


class BatchedPlan:
    """E copies of one world, planned a timestep at a time, robot by robot: ``gains`` of
    candidate cells given the visits so far (this timestep's included), ``place`` one of them,
    ``end_timestep`` to commit the timestep. The rewards are those of ``InformationState``
    (``mi_gain`` or ``eq4``), exact: a cell visited or taken earlier in the timestep earns 0.

    :param start: the world or worlds (a ``PlanStart``).
    :param n_worlds: E copies.
    :param capacity: how many robot-steps will be planned (columns to reserve).
    :param owner: (E,) which of ``start``'s worlds each copy starts from (None: its first).
    :param workspace: the conditioner's reusable buffers (``scratch``); the plan made with a
        workspace must be out of use before the next plan is made with it.
    """

    def __init__(
        self,
        start: PlanStart,
        n_worlds: int,
        capacity: int,
        owner: np.ndarray | None = None,
        workspace: dict[str, np.ndarray] | None = None,
    ) -> None:
        self.prior = start.prior
        self.reward = start.reward
        self.n_worlds = n_worlds
        owner = np.zeros(n_worlds, np.intp) if owner is None else np.asarray(owner, np.intp)
        self.conditioner = PlanConditioner(
            start.matrices, start.diags, n_worlds, capacity, start.describe, owner, workspace
        )
        self._visited = start.visited[owner]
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

    def greedy(
        self, here: np.ndarray, tie_tol: float, table: tuple[np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Deterministic SSPG's move from cell ``here[e]`` in every world: ``gains`` of the 8
        moves (``table``: ``suite.env.rules.move_table``), the on-grid move of largest gain (the
        lowest move index within ``tie_tol`` of it) and ``place`` of it; returns the chosen
        cells (E,) and their rewards (E,). Through ``suite.gp.compiled.greedy`` where it is
        enabled (one pass per world, the same values to rounding), else these numpy calls."""
        c = self.conditioner
        targets, ok = table[0][here], table[1][here]
        if not compiled.ENABLED:
            gains = self.gains(targets, ok)
            masked = np.where(ok, gains, -np.inf)
            best = masked.max(axis=1, keepdims=True)
            choice = np.argmax(masked >= best - tie_tol, axis=1)  # the first of the ties
            rewards = self.place(choice)
            return targets[np.arange(len(choice)), choice], rewards
        if PRODUCTS is not None and c.b:  # the query's products, counted as numpy computes them
            w, m = len(c._rows), targets.shape[1]
            if c.k:
                PRODUCTS.append((w, c.b, c.k, m))
            PRODUCTS.append((w, c.b, c.b, m))
        cells, rewards = np.empty(self.n_worlds, np.intp), np.empty(self.n_worlds)
        lam = self.prior.precision_diag
        done = compiled.greedy(
            here, table[0], table[1], self._taken, c.n_matrices, c._which, c._flat, c.diag,
            c._vt, c.k, c.b, c._pc, c._pf, c._linv, c._vp, lam, tie_tol, cells, rewards,
        )  # fmt: skip
        if not done:
            raise singular("a lookahead", c._describe)
        c.b += 1
        self._query = None
        return cells, rewards

    def end_timestep(self) -> None:
        """Commit the timestep's placements."""
        self.conditioner.end_timestep()
        self._visited = self._taken.copy()
