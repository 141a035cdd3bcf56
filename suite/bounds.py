"""A certified upper bound on the objective any team can reach from given start cells.

The objective is f(B) = F(B) − F(V_0), F(S) = I(Z_S ; Z_{all∖S}), over visited sets B ⊇ V_0 (the start
cells) with |B ∖ V_0| ≤ K = n · budget new cells, each reachable: a robot moves one cell (8-connected)
per step, so it can only reach cells within Chebyshev distance ``budget`` of its start.

**F is submodular.** δ_y(A) = F(A ∪ y) − F(A) = H(y | A) − H(y | all ∖ (A ∪ y)); the first term can
only shrink and the second only grow as A grows (conditioning never increases entropy), so δ_y(A)
is non-increasing in A. F is not monotone: δ_y(A) < 0 happens late.

**The bound.** For any set A and submodular f (Nemhauser et al. 1978; Krause et al. 2008, for
non-monotone f):

    f(B) ≤ f(A) + Σ_{y ∈ B∖A} δ_y(A) − Σ_{y ∈ A∖B} δ_y(A ∪ B ∖ y).

Submodularity gives δ_y(A ∪ B ∖ y) ≥ δ_y(all ∖ y) = F(all) − F(all ∖ y) = −F({y}) (F(S) = F(S̄)),
so the last sum is at most Σ_{y ∈ A∖V_0} c_y with c_y = F({y}) = ½ log(Σ_yy Λ_yy) ≥ 0 (A ∖ B ⊆ A ∖ V_0
because V_0 ⊆ B). B ∖ A holds at most K reachable cells, so the middle sum is at most the sum of the
K largest positive δ_y(A) over reachable y ∉ A. Every A gives a valid bound; we evaluate it at each
prefix A_j = V_0 ∪ {g_1, …, g_j} of the greedy sequence (unconstrained greedy over reachable cells)
and return the minimum:

    U = min_j [ f(A_j) + top_K⁺{δ_y(A_j) : y reachable, y ∉ A_j} + Σ_{i ≤ j} c_{g_i} ].

At j = 0 the correction vanishes and U ≤ the sum of the K largest single-cell gains from V_0.

**The block bound** (``block_bound``, tighter). Let g(X) = F(V_0 ∪ X) − F(V_0) over the new cells X.
g is submodular with g(∅) = 0, so for disjoint X_1, X_2 submodularity alone (monotone or not) gives
g(X_1 ∪ X_2) + g(∅) ≤ g(X_1) + g(X_2): g is subadditive over disjoint parts. Split the reachable
cells into the blocks P_1, …, P_m of a rectangular grid partition; then for every feasible X

    g(X) ≤ Σ_b g(X ∩ P_b) ≤ Σ_b G_b(|X ∩ P_b|),   G_b(s) = max{g(Y) : Y ⊆ P_b, |Y| ≤ s},

and Σ_b |X ∩ P_b| = |X| ≤ K. So max g ≤ max{Σ_b G_b(s_b) : Σ_b s_b ≤ K, s_b ≤ cap_b}, a knapsack
solved exactly by dynamic programming over the blocks. cap_b bounds how many cells of P_b the
team can visit: robot r can stand in P_b only from step d_rb (its start's Chebyshev distance to
the block) on, so cap_b = min(|P_b|, Σ_r max(0, budget − d_rb + 1)). G_b is exact: every subset of
a block is enumerated, with g(Y) = ½ [log det (Σ_{·|V_0})_YY + log det (Λ_{·|V_0})_YY], the two
Schur complements on V_0 (from F(S) = ½ [log|Σ_SS| + log|Λ_SS|] and the block determinant
formula). Every partition gives a bound, so the minimum over several offsets of it is one too.
A slack of 1e-8 nats per block covers rounding.

``upper_bound`` returns the smaller of the two bounds.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence

import numpy as np

from suite.env import EnvConfig, prior_of
from suite.gp import ConditioningError, InformationState, mutual_information


def reachable_cells(config: EnvConfig, starts: Sequence[tuple[int, int]]) -> np.ndarray:
    """Boolean mask (N,) of cells some robot can reach within its budget (Chebyshev distance)."""
    rows, cols = np.divmod(np.arange(config.n_cells), config.width)
    mask = np.zeros(config.n_cells, dtype=bool)
    for r, c in starts:
        mask |= np.maximum(np.abs(rows - r), np.abs(cols - c)) <= config.budget_moves
    return mask


#: the block shape ``upper_bound`` uses (3 × 4: 4,096 subsets a block, enumerated exactly; on
#: the 19×19, 7-robot, 40% world it takes the bound from 239 to 188 nats in 0.1 s, where 3 × 3
#: gives 195, 4 × 4 gives 182 in 1.6 s, and shifting the partition moves it by under 1 nat)
BLOCK = (3, 4)
#: the largest block ``block_bound`` enumerates exactly (2**16 subsets)
MAX_BLOCK_CELLS = 16
#: rounding slack added per block (nats)
BLOCK_SLACK = 1e-8


def upper_bound(
    config: EnvConfig,
    starts: Sequence[tuple[int, int]] | None = None,
    max_prefix: int | None = None,
    block: tuple[int, int] | None = BLOCK,
) -> float:
    """Certified upper bound on F(V_T) − F(V_0) from ``starts`` (default: the config's explicit ones):
    the smaller of ``greedy_prefix_bound`` and ``block_bound`` (see the module's docstring).

    :param config: the world (grid, prior, robots, budget).
    :param starts: start cells (row, col), one per robot.
    :param max_prefix: evaluate greedy prefixes up to this length (default K = robots × budget).
    :param block: the block shape of ``block_bound`` (None: the greedy-prefix bound alone).
    """
    starts = _checked_starts(config, starts)
    bound = greedy_prefix_bound(config, starts, max_prefix)
    if block is not None:
        bound = min(bound, block_bound(config, starts, block))
    return bound


def _checked_starts(
    config: EnvConfig, starts: Sequence[tuple[int, int]] | None
) -> list[tuple[int, int]]:
    if starts is None:
        if isinstance(config.starts, str):
            raise ValueError(
                "starts: give the start cells, or a config with explicit starts "
                f"(this one has starts={config.starts!r})"
            )
        starts = config.starts
    starts = [(int(r), int(c)) for r, c in starts]
    if len(starts) != config.n_robots or len(set(starts)) != len(starts):
        raise ValueError(
            f"starts must be {config.n_robots} distinct (row, col) cells, got {starts}"
        )
    return starts


def greedy_prefix_bound(
    config: EnvConfig,
    starts: Sequence[tuple[int, int]] | None = None,
    max_prefix: int | None = None,
) -> float:
    """The non-monotone submodular bound at the greedy prefixes (the module's docstring)."""
    starts = _checked_starts(config, starts)
    prior = prior_of(config)
    start_cells = [r * config.width + c for r, c in starts]
    k_new = config.robot_steps_per_episode
    candidates = np.flatnonzero(reachable_cells(config, starts))
    candidates = np.setdiff1d(candidates, start_cells)
    k_new = min(k_new, len(candidates))
    if k_new == 0:
        return 0.0
    # c_y = F({y}) = ½ log(Σ_yy Λ_yy): the most a set can lose by holding y (see the docstring)
    correction = 0.5 * np.log(prior.covariance_diag * prior.precision_diag)
    state = InformationState(prior, "mi_gain", capacity=len(start_cells) + k_new + 1)
    state.reset(start_cells)
    f_a, penalty, best = 0.0, 0.0, np.inf
    steps = k_new if max_prefix is None else min(k_new, max_prefix)
    for _ in range(steps + 1):
        fresh = candidates[~state.visited[candidates]]
        gains = state.gains(fresh)
        top = np.sort(np.maximum(gains, 0.0))[::-1][:k_new].sum()
        best = min(best, f_a + top + penalty)
        if len(fresh) == 0:
            break
        pick = int(np.argmax(gains))
        f_a += float(gains[pick])
        penalty += float(correction[fresh[pick]])
        state.visit(int(fresh[pick]))
        state.commit()
    return float(best)


@functools.lru_cache(maxsize=32)
def _subsets(b: int) -> list[np.ndarray]:
    """For s = 1..b, the s-subsets of range(b) as a (C(b, s), s) index array."""
    return [
        np.array(list(itertools.combinations(range(b), s)), dtype=np.intp) for s in range(1, b + 1)
    ]


def _schur(m: np.ndarray, on: np.ndarray) -> np.ndarray:
    """M − M_·A M_AA⁻¹ M_A· (the matrix of the cells given A), by a Cholesky solve."""
    chol = np.linalg.cholesky(m[np.ix_(on, on)])
    w = np.linalg.solve(chol, m[on])
    return m - w.T @ w


def _block_gains(
    sigma: np.ndarray, lam: np.ndarray, blocks: list[np.ndarray], describe: str
) -> list[np.ndarray]:
    """G_b(s) for s = 0..|P_b| of each block: the largest g over its subsets of at most s cells,
    every subset enumerated (blocks of one size at once, one batched log-determinant per size)."""
    out: list[np.ndarray] = [np.zeros(1)] * len(blocks)
    by_size: dict[int, list[int]] = {}
    for i, cells in enumerate(blocks):
        by_size.setdefault(len(cells), []).append(i)
    for b, members in by_size.items():
        cells = np.stack([blocks[i] for i in members])  # (nb, b)
        a = sigma[cells[:, :, None], cells[:, None, :]]  # (nb, b, b)
        c = lam[cells[:, :, None], cells[:, None, :]]
        best = np.zeros((len(members), b + 1))
        for s, idx in enumerate(_subsets(b), start=1):
            rows, cols = idx[:, :, None], idx[:, None, :]
            sign_a, log_a = np.linalg.slogdet(a[:, rows, cols])
            sign_c, log_c = np.linalg.slogdet(c[:, rows, cols])
            if np.any(sign_a <= 0) or np.any(sign_c <= 0):
                raise ConditioningError(
                    "block bound: a block's conditional covariance or precision is not positive "
                    f"definite ({describe}); increase nugget or reduce lengthscale"
                )
            best[:, s] = np.maximum(best[:, s - 1], 0.5 * (log_a + log_c).max(axis=1))
        for row, i in enumerate(members):
            out[i] = best[row]
    return out


def block_bound(
    config: EnvConfig,
    starts: Sequence[tuple[int, int]] | None = None,
    block: tuple[int, int] = BLOCK,
    offsets: Sequence[tuple[int, int]] | None = None,
) -> float:
    """Certified upper bound by subadditivity over the blocks of a grid partition (the module's
    docstring): the minimum over ``offsets`` of the knapsack of the blocks' exact best-subset
    gains.

    :param block: (rows, cols) of a block; at most ``MAX_BLOCK_CELLS`` cells.
    :param offsets: (row, col) shifts of the partition, each in [0, block) (default: (0, 0) only).
    """
    starts = _checked_starts(config, starts)
    bh, bw = block
    if not (isinstance(bh, int) and isinstance(bw, int) and bh >= 1 and bw >= 1):
        raise ValueError(f"block must be two integers ≥ 1, got {block!r}")
    if bh * bw > MAX_BLOCK_CELLS:
        raise ValueError(
            f"block: at most {MAX_BLOCK_CELLS} cells are enumerated exactly, got {bh}×{bw}"
        )
    if offsets is None:
        offsets = [(0, 0)]
    for oy, ox in offsets:
        if not (0 <= oy < bh and 0 <= ox < bw):
            raise ValueError(f"offsets must lie in [0, {bh}) × [0, {bw}), got {(oy, ox)}")
    prior = prior_of(config)
    start_cells = np.array([r * config.width + c for r, c in starts], dtype=np.intp)
    moves = config.budget_moves
    k_new = config.n_robots * moves
    free = reachable_cells(config, starts)
    free[start_cells] = False
    if k_new == 0 or not free.any():
        return 0.0
    sigma = _schur(prior.covariance(), start_cells)
    lam = _schur(prior.precision(), start_cells)
    rows, cols = np.divmod(np.arange(config.n_cells), config.width)
    describe = f"lengthscale={config.lengthscale}, nugget={config.nugget}"
    best = np.inf
    for oy, ox in offsets:
        label = ((rows + oy) // bh) * (config.width + bw) + (cols + ox) // bw
        blocks = [np.flatnonzero(free & (label == lab)) for lab in np.unique(label[free])]
        gains = _block_gains(sigma, lam, blocks, describe)
        dp = np.zeros(k_new + 1)  # dp[k]: the most the blocks so far give with k cells
        for cells, g in zip(blocks, gains):
            # robot r can stand in the block only from step d_rb on
            dist = np.array(
                [
                    np.maximum(np.abs(rows[cells] - r), np.abs(cols[cells] - c)).min()
                    for r, c in starts
                ]
            )
            cap = min(len(cells), int(np.maximum(moves - dist + 1, 0).sum()), k_new)
            new = dp.copy()
            for s in range(1, cap + 1):
                new[s:] = np.maximum(new[s:], dp[: k_new + 1 - s] + g[s])
            dp = new
        best = min(best, float(dp[-1]) + BLOCK_SLACK * len(blocks))
    return best


def objective_of_cells(config: EnvConfig, starts: Sequence[int], visited: Sequence[int]) -> float:
    """F(V) − F(V_0) for explicit cell indices (used by the brute-force checks)."""
    prior = prior_of(config)
    return mutual_information(prior, set(visited) | set(starts)) - mutual_information(prior, starts)
