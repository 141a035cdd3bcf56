"""The exact optimum of an episode: branch and bound over the team's moves, with a certified bound
at every node.

**The problem.** From the start cells V_0, the n robots make T moves each, in the env's order
(timestep by timestep, robot 0 first); every move is admissible (on the grid). The plan's value is
f = F(V_T) − F(V_0), F(S) = I(Z_S ; Z_{all∖S}), the objective every method is scored by. The search
visits the decisions d = 0 … nT − 1 in that order (decision d moves robot d mod n in timestep
d div n), so a node is a prefix of a joint plan: the cells visited so far V, where the robots
stand, and its value f(V) = F(V) − F(V_0).

**The gains.** δ_y(V) = F(V ∪ y) − F(V) = ½ log(σ²_{y|V} · λ_{y|V}), where σ²_{y|V} is y's
variance given V and λ_{y|V} = Λ_yy − Λ_yV Λ_VV⁻¹ Λ_Vy (Λ = Σ⁻¹) is the precision of y in the
marginal of the cells not in V, so that H(y | all ∖ (V ∪ y)) = ½ log(2πe / λ_{y|V}). Both are
Schur complements, kept by appending one Cholesky row of Σ and one of Λ per newly visited cell
(O(|V| · M) a visit, M the cells still reachable). A move onto a visited cell earns 0.

**The node bound.** F is submodular (``suite.bounds``), so any completion that visits the new
cells X from V earns f(V ∪ X) − f(V) ≤ Σ_{y ∈ X} δ_y(V), and only positive terms can help. Robot r
has m_r moves left and stands at p_r; its k-th next move lands within Chebyshev distance k of
p_r. Assign each new cell of X to the first robot that visits it: robot r's cells are distinct,
at most m_r, and at most k of them lie within distance k… more exactly, they fill the slots
k = 1 … m_r with slot k's cell within distance k of p_r. So

    U_r = the most Σ δ⁺ a matching of robot r's slots to distinct unvisited cells can reach,

computed exactly by filling the slots from the nearest (k = 1) outward with the largest unused
gain in reach (for nested sets, an exchange argument shows this greedy is optimal), and
Σ_r U_r bounds the completion. So does the sum of the R = Σ_r m_r largest positive gains over
every cell some robot can still reach (the cells are distinct). The node's bound is
f(V) + min(Σ_r U_r, top_R). A node whose bound is at most the best plan found (the incumbent, at
first the rollout planner's plan) plus ``tol`` cannot hold a better plan and is cut.

**The search** is depth-first, each node's children in decreasing order of their bounds, the
children of the last decision scored directly (their value is exact). The open nodes when the
search stops are the unexplored children along the current path: the largest of their bounds (or
the incumbent plus ``tol``) is a certified upper bound on every plan, so a search stopped at its
node or time limit returns its best plan and that bound (an anytime bound). A finished search
proves its plan optimal to within ``tol`` (1e-9 nats).

The search runs as one compiled pass (numba) in chunks of nodes, between which the time limit is
read; ``tests/test_exact.py`` checks it against the enumeration of every joint plan with direct
log-determinants.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from suite.bounds import reachable_cells
from suite.env import EnvConfig, prior_of
from suite.env.config import MOVES
from suite.gp.compiled import _kernel, njit

#: a proof's tolerance (nats): a node is cut when its bound is at most the incumbent plus this
TOL = 1e-9
#: nodes between two readings of the clock
CHUNK = 20_000
#: the most decisions (robots × moves) a search takes: its state is (decisions + 1) × 8 × cells
MAX_DECISIONS = 64
#: the most bytes a search's state may take
MAX_STATE_BYTES = 2 * 2**30


@dataclass(frozen=True)
class Solution:
    """What ``solve`` found.

    :param value: the best plan's objective f = F(V_T) − F(V_0) (nats).
    :param plan: its moves, (T, n) action indices (``suite.env.config.MOVES`` order).
    :param bound: a certified upper bound on every plan's objective; within ``tol`` of ``value``
        when ``proven``.
    :param proven: the search finished, so ``value`` is the optimum (to ``tol``).
    :param nodes: nodes expanded.
    :param seconds: wall time of the search (the incumbent's given, not made here).
    :param incumbent: the objective of the plan the search started from (-inf if none).
    """

    value: float
    plan: np.ndarray
    bound: float
    proven: bool
    nodes: int
    seconds: float
    incumbent: float

    @property
    def gap(self) -> float:
        """bound − value (nats): 0 to ``tol`` when proven."""
        return self.bound - self.value


def state_bytes(config: EnvConfig, starts: Sequence[tuple[int, int]]) -> int:
    """The memory a search of ``config`` from ``starts`` takes (its per-level state)."""
    m = int(reachable_cells(config, starts).sum())
    d = config.n_robots * config.budget_moves
    return 8 * ((d + 1) * 8 * 4 * m + (d + 1) * 4 * m + 2 * (d + config.n_robots) * m)


def check_solvable(config: EnvConfig, starts: Sequence[tuple[int, int]]) -> None:
    """ValueError, before any work, where a search of ``config`` would not fit: too many
    decisions or too much state memory (with the estimate)."""
    d = config.n_robots * config.budget_moves
    if d > MAX_DECISIONS:
        raise ValueError(
            f"exact solve: {config.n_robots} robots × {config.budget_moves} moves = {d} "
            f"decisions; at most {MAX_DECISIONS} are searched (its nodes grow about 3× a "
            "decision)"
        )
    need = state_bytes(config, starts)
    if need > MAX_STATE_BYTES:
        raise ValueError(
            f"exact solve: its state would take {need / 2**30:.1f} GiB, more than the "
            f"{MAX_STATE_BYTES / 2**30:.0f} GiB allowed"
        )


def _checked(config: EnvConfig, starts: Sequence[tuple[int, int]]) -> list[tuple[int, int]]:
    out = [(int(r), int(c)) for r, c in starts]
    if len(out) != config.n_robots or len(set(out)) != len(out):
        raise ValueError(f"starts must be {config.n_robots} distinct (row, col) cells, got {out}")
    for r, c in out:
        if not (0 <= r < config.height and 0 <= c < config.width):
            raise ValueError(f"starts: ({r}, {c}) is off the {config.height}×{config.width} grid")
    return out


def plan_value(config: EnvConfig, starts: Sequence[tuple[int, int]], plan: np.ndarray) -> float:
    """The objective of ``plan`` (T, n) from ``starts`` by the env's rules (an off-grid move stays;
    ValueError naming it, since no search makes one)."""
    from suite.bounds import objective_of_cells

    cells = _cells_of(config, starts, plan)
    visited = {c for path in cells for c in path}
    start_cells = [r * config.width + c for r, c in starts]
    return objective_of_cells(config, start_cells, sorted(visited))


def _cells_of(
    config: EnvConfig, starts: Sequence[tuple[int, int]], plan: np.ndarray
) -> list[list[int]]:
    plan = np.asarray(plan)
    if plan.shape != (config.budget_moves, config.n_robots):
        raise ValueError(
            f"plan must have shape (moves, robots) = "
            f"{(config.budget_moves, config.n_robots)}, got {plan.shape}"
        )
    paths = [[r * config.width + c] for r, c in starts]
    where = [list(s) for s in starts]
    for t in range(plan.shape[0]):
        for i in range(plan.shape[1]):
            a = int(plan[t, i])
            if not 0 <= a < len(MOVES):
                raise ValueError(f"plan[{t}, {i}] = {a}: an action is an integer in [0, 8)")
            r, c = where[i][0] + MOVES[a][0], where[i][1] + MOVES[a][1]
            if not (0 <= r < config.height and 0 <= c < config.width):
                raise ValueError(f"plan[{t}, {i}] = {a} leaves the grid from {tuple(where[i])}")
            where[i] = [r, c]
            paths[i].append(r * config.width + c)
    return paths


if njit is not None:

    @_kernel()
    def _slot_bound(
        weights: np.ndarray,
        cells: np.ndarray,
        count: int,
        skip: int,
        rows: np.ndarray,
        cols: np.ndarray,
        pos: np.ndarray,
        left: np.ndarray,
        used: np.ndarray,
        walk: np.ndarray,
    ) -> float:
        """min(Σ_r min(U_r, W_r), top_R) of the module's docstring from gains sorted in
        decreasing order (``weights``, of ``cells``; only positive ones given), cell ``skip``
        left out; ``walk[r]`` is W_r."""
        n = pos.shape[0]
        total_left = 0
        for j in range(n):
            total_left += left[j]
        top = 0.0
        taken = 0
        for i in range(count):
            if taken == total_left:
                break
            v = cells[i]
            if v == skip:
                continue
            for j in range(n):
                if left[j] > 0:
                    dd = max(abs(rows[v] - rows[pos[j]]), abs(cols[v] - cols[pos[j]]))
                    if dd <= left[j]:
                        top += weights[i]
                        taken += 1
                        break
        per_robot = 0.0
        for j in range(n):
            m = left[j]
            if m == 0:
                continue
            for i in range(count):
                used[i] = False
            mine = 0.0
            for k in range(1, m + 1):
                for i in range(count):
                    if used[i]:
                        continue
                    v = cells[i]
                    if v == skip:
                        continue
                    dd = max(abs(rows[v] - rows[pos[j]]), abs(cols[v] - cols[pos[j]]))
                    if dd <= k:
                        used[i] = True
                        mine += weights[i]
                        break
                if mine >= walk[j]:
                    break
            per_robot += min(mine, walk[j])
            if per_robot >= top:
                return top
        return per_robot

    @_kernel()
    def _walk_table(
        e, sig, lamm, nb, s, lam, active, n_active, visited, w, lw, k, depth_max, mark, dp
    ) -> None:
        """dp[h, u]: the most a walk of h moves from cell u can earn when its step onto v from u
        counts ε(u, v) = δ_v(V ∪ u)⁺ (0 onto a visited cell), over level ``e``'s active cells
        (the module's docstring: W_r = dp[m_r, p_r])."""
        na = n_active[e]
        for i in range(na):
            mark[active[e, i]] = e + 1
        for i in range(na):
            dp[0, active[e, i]] = 0.0
        for h in range(1, depth_max + 1):
            for i in range(na):
                dp[h, active[e, i]] = 0.0
        if depth_max == 0:
            return
        # the first layer, with ε computed on the way
        for i in range(na):
            u = active[e, i]
            u_seen = visited[u]
            su = s[e, u]
            lu = lam[e, u]
            best1 = 0.0
            for a in range(8):
                v = nb[u, a]
                if v < 0 or mark[v] != e + 1 or visited[v] or v == u:
                    continue
                if u_seen:
                    p = s[e, v] * lam[e, v]
                else:
                    c1 = sig[u, v]
                    c2 = lamm[u, v]
                    for j in range(k):
                        c1 -= w[j, u] * w[j, v]
                        c2 -= lw[j, u] * lw[j, v]
                    p = (s[e, v] - c1 * c1 / su) * (lam[e, v] - c2 * c2 / lu)
                eps = 0.5 * math.log(p) if p > 1.0 else 0.0
                if eps > best1:
                    best1 = eps
                # keep ε for the later layers
                dp[depth_max + 1 + a, u] = eps
            for a in range(8):
                v = nb[u, a]
                if v < 0 or mark[v] != e + 1 or visited[v] or v == u:
                    dp[depth_max + 1 + a, u] = -1.0 if (v < 0 or mark[v] != e + 1) else 0.0
            dp[1, u] = best1
        for h in range(2, depth_max + 1):
            for i in range(na):
                u = active[e, i]
                bh = 0.0
                for a in range(8):
                    eps = dp[depth_max + 1 + a, u]
                    if eps < 0.0:
                        continue
                    x = eps + dp[h - 1, nb[u, a]]
                    if x > bh:
                        bh = x
                dp[h, u] = bh

    @_kernel()
    def _remaining(e: int, n_robots: int, n_moves: int, left: np.ndarray) -> None:
        """The moves each robot has left after ``e`` decisions."""
        t = e // n_robots
        r = e % n_robots
        for j in range(n_robots):
            left[j] = n_moves - t - (1 if j < r else 0)

    @_kernel()
    def _expand(
        e,
        n_robots,
        n_moves,
        nb,
        rows,
        cols,
        pos,
        val,
        s,
        lam,
        active,
        n_active,
        visited,
        moves,
        ch_move,
        ch_bound,
        ch_ord,
        ch_count,
        ch_next,
        best,
        best_plan,
        tol,
        left,
        weights,
        wcells,
        used,
        tmp_pos,
        sig,
        lamm,
        w,
        lw,
        nrow,
        mark,
        dp,
        walk,
    ) -> None:
        """The children of level ``e`` (the state after ``e`` decisions), if its own bound does
        not cut it: the leaves scored into the incumbent, the others kept with a bound from
        level ``e``'s gains (valid for the child by submodularity), in decreasing bound."""
        total = n_robots * n_moves
        ch_count[e] = 0
        ch_next[e] = 0
        na = n_active[e]
        # level e's positive gains, sorted
        count = 0
        for i in range(na):
            v = active[e, i]
            if visited[v]:
                continue
            p = s[e, v] * lam[e, v]
            if p > 1.0:
                weights[count] = 0.5 * math.log(p)
                wcells[count] = v
                count += 1
        order = np.argsort(-weights[:count])
        sw = weights[:count][order]
        sc = wcells[:count][order]
        robot = e % n_robots
        for j in range(n_robots):
            tmp_pos[j] = pos[e, j]
        _remaining(e, n_robots, n_moves, left)
        reach = 0
        for j in range(n_robots):
            reach = max(reach, left[j])
        if reach >= 2:  # with one move left a walk's bound is the slot bound
            _walk_table(
                e, sig, lamm, nb, s, lam, active, n_active, visited, w, lw, nrow[e], reach, mark, dp
            )
        else:
            for i in range(na):
                dp[0, active[e, i]] = 1e300
                dp[1, active[e, i]] = 1e300
        if e > 0:  # the node's own bound, from its own gains
            for j in range(n_robots):
                walk[j] = dp[left[j], tmp_pos[j]]
            own = val[e] + _slot_bound(sw, sc, count, -1, rows, cols, tmp_pos, left, used, walk)
            if own <= best[0] + tol:
                return
        _remaining(e + 1, n_robots, n_moves, left)
        p0 = pos[e, robot]
        kept = 0
        for a in range(8):
            q = nb[p0, a]
            if q < 0:
                continue
            fresh = not visited[q]
            gain = 0.5 * math.log(s[e, q] * lam[e, q]) if fresh else 0.0
            value = val[e] + gain
            if e + 1 == total:  # a leaf: its value is exact
                if value > best[0]:
                    best[0] = value
                    for d in range(e):
                        best_plan[d] = moves[d]
                    best_plan[e] = a
                continue
            tmp_pos[robot] = q
            for j in range(n_robots):
                walk[j] = dp[left[j], tmp_pos[j]]
            bound = value + _slot_bound(
                sw, sc, count, q if fresh else -1, rows, cols, tmp_pos, left, used, walk
            )
            if bound <= best[0] + tol:
                continue
            ch_move[e, kept] = a
            ch_bound[e, kept] = bound
            kept += 1
        for i in range(kept):
            ch_ord[e, i] = i
        for i in range(1, kept):
            j = i
            while j > 0 and ch_bound[e, ch_ord[e, j]] > ch_bound[e, ch_ord[e, j - 1]]:
                ch_ord[e, j], ch_ord[e, j - 1] = ch_ord[e, j - 1], ch_ord[e, j]
                j -= 1
        ch_count[e] = kept

    @_kernel()
    def _search(
        sig,
        lamm,
        nb,
        rows,
        cols,
        n_robots,
        n_moves,
        pos,
        val,
        nrow,
        s,
        lam,
        active,
        n_active,
        added,
        moves,
        ch_move,
        ch_bound,
        ch_ord,
        ch_count,
        ch_next,
        w,
        lw,
        visited,
        status,
        best,
        best_plan,
        tol,
        chunk,
        left,
        weights,
        wcells,
        used,
        tmp_pos,
        mark,
        dp,
        walk,
    ) -> int:
        """Run the search for up to ``chunk`` nodes from where ``status`` (depth, nodes,
        started) says it stands; 1 when it has finished, 0 when it stopped at the chunk's end.
        Level d holds the state after d decisions: positions, value, the conditional variances
        ``s`` and precisions ``lam`` of its active cells (those a robot still reaches), and its
        children; ``w`` and ``lw`` hold the Cholesky rows of the visited cells along the path."""
        depth = status[0]
        nodes = status[1]
        stop = nodes + chunk
        if status[2] == 0:  # expand the root first
            _expand(
                0,
                n_robots,
                n_moves,
                nb,
                rows,
                cols,
                pos,
                val,
                s,
                lam,
                active,
                n_active,
                visited,
                moves,
                ch_move,
                ch_bound,
                ch_ord,
                ch_count,
                ch_next,
                best,
                best_plan,
                tol,
                left,
                weights,
                wcells,
                used,
                tmp_pos,
                sig,
                lamm,
                w,
                lw,
                nrow,
                mark,
                dp,
                walk,
            )
            status[2] = 1
            nodes += 1
        while True:
            if nodes >= stop:
                status[0] = depth
                status[1] = nodes
                return 0
            i = ch_next[depth]
            c = ch_ord[depth, i] if i < ch_count[depth] else 0
            if i < ch_count[depth] and ch_bound[depth, c] > best[0] + tol:
                ch_next[depth] = i + 1
                e = depth + 1
                robot = depth % n_robots
                for j in range(n_robots):
                    pos[e, j] = pos[depth, j]
                a = ch_move[depth, c]
                q = nb[pos[depth, robot], a]
                pos[e, robot] = q
                moves[depth] = a
                # the child's active cells: those some robot still reaches after it
                _remaining(e, n_robots, n_moves, left)
                na = n_active[depth]
                cnt = 0
                for i2 in range(na):
                    v = active[depth, i2]
                    for j in range(n_robots):
                        if left[j] > 0:
                            dd = max(abs(rows[v] - rows[pos[e, j]]), abs(cols[v] - cols[pos[e, j]]))
                            if dd <= left[j]:
                                active[e, cnt] = v
                                cnt += 1
                                break
                n_active[e] = cnt
                k = nrow[depth]
                if visited[q]:
                    val[e] = val[depth]
                    added[e] = -1
                    nrow[e] = k
                    for i2 in range(cnt):
                        v = active[e, i2]
                        s[e, v] = s[depth, v]
                        lam[e, v] = lam[depth, v]
                else:  # one Cholesky row of Σ and of Λ for q, over the child's active cells
                    val[e] = val[depth] + 0.5 * math.log(s[depth, q] * lam[depth, q])
                    sq = math.sqrt(s[depth, q])
                    lq = math.sqrt(lam[depth, q])
                    for i2 in range(cnt):
                        v = active[e, i2]
                        acc = sig[q, v]
                        acc2 = lamm[q, v]
                        for j in range(k):
                            acc -= w[j, q] * w[j, v]
                            acc2 -= lw[j, q] * lw[j, v]
                        x = acc / sq
                        y = acc2 / lq
                        w[k, v] = x
                        lw[k, v] = y
                        s[e, v] = s[depth, v] - x * x
                        lam[e, v] = lam[depth, v] - y * y
                    visited[q] = True
                    added[e] = q
                    nrow[e] = k + 1
                nodes += 1
                _expand(
                    e,
                    n_robots,
                    n_moves,
                    nb,
                    rows,
                    cols,
                    pos,
                    val,
                    s,
                    lam,
                    active,
                    n_active,
                    visited,
                    moves,
                    ch_move,
                    ch_bound,
                    ch_ord,
                    ch_count,
                    ch_next,
                    best,
                    best_plan,
                    tol,
                    left,
                    weights,
                    wcells,
                    used,
                    tmp_pos,
                    sig,
                    lamm,
                    w,
                    lw,
                    nrow,
                    mark,
                    dp,
                    walk,
                )
                depth = e
            else:
                ch_next[depth] = ch_count[depth]
                if depth == 0:
                    status[0] = 0
                    status[1] = nodes
                    return 1
                if added[depth] >= 0:
                    visited[added[depth]] = False
                depth -= 1


def _root(config: EnvConfig, starts: list[tuple[int, int]]):
    """The compact cells (those some robot can reach), their Σ and Λ entries, the move table
    over them, and the root's conditioning on the start cells."""
    prior = prior_of(config)
    cells = np.flatnonzero(reachable_cells(config, starts))
    index = np.full(config.n_cells, -1, dtype=np.int64)
    index[cells] = np.arange(len(cells))
    sig = np.ascontiguousarray(prior.covariance()[np.ix_(cells, cells)])
    lamm = np.ascontiguousarray(prior.precision()[np.ix_(cells, cells)])
    rows, cols = np.divmod(cells, config.width)
    nb = np.full((len(cells), 8), -1, dtype=np.int64)
    for a, (dr, dc) in enumerate(MOVES):
        r, c = rows + dr, cols + dc
        ok = (r >= 0) & (r < config.height) & (c >= 0) & (c < config.width)
        target = np.where(ok, index[np.where(ok, r * config.width + c, 0)], -1)
        nb[:, a] = target
    start_idx = np.array([index[r * config.width + c] for r, c in starts], dtype=np.int64)
    # the Cholesky rows of the start cells, as the search appends them
    k0 = len(start_idx)
    w = np.zeros((k0, len(cells)))
    lw = np.zeros((k0, len(cells)))
    s = np.diag(sig).copy()
    lam = np.diag(lamm).copy()
    for k, q in enumerate(start_idx):
        w[k] = (sig[q] - w[:k, q] @ w[:k]) / np.sqrt(s[q])
        lw[k] = (lamm[q] - lw[:k, q] @ lw[:k]) / np.sqrt(lam[q])
        s -= w[k] ** 2
        lam -= lw[k] ** 2
        s[q] = lam[q] = 0.0
    return (
        cells,
        sig,
        lamm,
        nb,
        rows.astype(np.int64),
        cols.astype(np.int64),
        start_idx,
        w,
        lw,
        s,
        lam,
    )


def solve(
    config: EnvConfig,
    starts: Sequence[tuple[int, int]],
    incumbent: np.ndarray | None = None,
    node_limit: int | None = None,
    time_limit: float | None = None,
    tol: float = TOL,
) -> Solution:
    """The best joint plan of ``config``'s team from ``starts`` (the module's docstring).

    :param incumbent: a plan (T, n) to start from (for example the rollout planner's); its
        objective is the first value a node must beat.
    :param node_limit: stop after about this many nodes (None: no limit).
    :param time_limit: stop after about this many seconds (None: no limit).
    :param tol: a node is cut when its bound is at most the best value plus ``tol``.
    :returns: the best plan found, with ``proven`` True when the search finished (then its
        value is the optimum to ``tol``), and a certified upper bound either way.
    """
    if njit is None:  # pragma: no cover - numba is a dependency
        raise RuntimeError("exact solve: needs numba (pip install numba)")
    starts = _checked(config, starts)
    for name, limit in (("node_limit", node_limit), ("time_limit", time_limit)):
        if limit is not None and not (isinstance(limit, (int, float)) and limit > 0):
            raise ValueError(f"{name} must be a positive number or None, got {limit!r}")
    if not (isinstance(tol, float) and tol >= 0):
        raise ValueError(f"tol must be a float ≥ 0, got {tol!r}")
    check_solvable(config, starts)
    n, t_moves = config.n_robots, config.budget_moves
    total = n * t_moves
    first = -np.inf
    if incumbent is not None:
        incumbent = np.asarray(incumbent, dtype=np.int64)
        first = plan_value(config, starts, incumbent)
    clock = time.perf_counter()
    cells, sig, lamm, nb, rows, cols, start_idx, w0, lw0, s0, lam0 = _root(config, starts)
    m, k0 = len(cells), len(start_idx)
    pos = np.zeros((total + 1, n), dtype=np.int64)
    pos[0] = start_idx
    val = np.zeros(total + 1)
    nrow = np.zeros(total + 1, dtype=np.int64)
    nrow[0] = k0
    s = np.zeros((total + 1, m))
    lam = np.zeros((total + 1, m))
    s[0], lam[0] = s0, lam0
    active = np.zeros((total + 1, m), dtype=np.int64)
    active[0] = np.arange(m)
    n_active = np.zeros(total + 1, dtype=np.int64)
    n_active[0] = m
    added = np.full(total + 1, -1, dtype=np.int64)
    moves = np.zeros(max(total, 1), dtype=np.int64)
    ch_move = np.zeros((total + 1, 8), dtype=np.int64)
    ch_bound = np.zeros((total + 1, 8))
    ch_count = np.zeros(total + 1, dtype=np.int64)
    ch_next = np.zeros(total + 1, dtype=np.int64)
    ch_ord = np.zeros((total + 1, 8), dtype=np.int64)
    w = np.zeros((k0 + total, m))
    lw = np.zeros((k0 + total, m))
    w[:k0], lw[:k0] = w0, lw0
    visited = np.zeros(m, dtype=np.bool_)
    visited[start_idx] = True
    status = np.zeros(3, dtype=np.int64)
    best = np.array([first])
    best_plan = np.zeros(max(total, 1), dtype=np.int64)
    if incumbent is not None:
        best_plan[:total] = incumbent.reshape(-1)  # (T, n) row-major: the decision order
    scratch = (
        np.zeros(n, dtype=np.int64),
        np.zeros(m),
        np.zeros(m, dtype=np.int64),
        np.zeros(m, dtype=np.bool_),
        np.zeros(n, dtype=np.int64),
        np.zeros(m, dtype=np.int64),
        np.zeros((t_moves + 9, m)),
        np.zeros(n),
    )
    if total == 0:
        return Solution(0.0, np.zeros((0, n), dtype=np.int64), 0.0, True, 0, 0.0, 0.0)
    done = False
    while not done:
        chunk = CHUNK if node_limit is None else max(1, min(CHUNK, node_limit - int(status[1])))
        done = bool(
            _search(
                sig,
                lamm,
                nb,
                rows,
                cols,
                n,
                t_moves,
                pos,
                val,
                nrow,
                s,
                lam,
                active,
                n_active,
                added,
                moves,
                ch_move,
                ch_bound,
                ch_ord,
                ch_count,
                ch_next,
                w,
                lw,
                visited,
                status,
                best,
                best_plan,
                tol,
                chunk,
                *scratch,
            )
        )
        out_of_nodes = node_limit is not None and status[1] >= node_limit
        out_of_time = time_limit is not None and time.perf_counter() - clock >= time_limit
        if out_of_nodes or out_of_time:
            break
    seconds = time.perf_counter() - clock
    bound = float(best[0]) + tol
    if not done:  # the open nodes: the unexplored children along the current path
        for d in range(int(status[0]) + 1):
            for i in range(int(ch_next[d]), int(ch_count[d])):
                bound = max(bound, float(ch_bound[d, ch_ord[d, i]]))
    if not np.isfinite(best[0]):  # no incumbent and no leaf reached yet
        return Solution(
            -np.inf,
            np.zeros((t_moves, n), dtype=np.int64),
            bound,
            False,
            int(status[1]),
            seconds,
            first,
        )
    plan = best_plan[:total].reshape(t_moves, n).copy()
    return Solution(float(best[0]), plan, bound, done, int(status[1]), seconds, first)
