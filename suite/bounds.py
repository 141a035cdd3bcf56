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
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from suite.env import EnvConfig, prior_of
from suite.gp import InformationState, mutual_information


def reachable_cells(config: EnvConfig, starts: Sequence[tuple[int, int]]) -> np.ndarray:
    """Boolean mask (N,) of cells some robot can reach within its budget (Chebyshev distance)."""
    rows, cols = np.divmod(np.arange(config.n_cells), config.width)
    mask = np.zeros(config.n_cells, dtype=bool)
    for r, c in starts:
        mask |= np.maximum(np.abs(rows - r), np.abs(cols - c)) <= config.budget_moves
    return mask


def upper_bound(
    config: EnvConfig,
    starts: Sequence[tuple[int, int]] | None = None,
    max_prefix: int | None = None,
) -> float:
    """Certified upper bound on F(V_T) − F(V_0) from ``starts`` (default: the config's explicit ones).

    :param config: the world (grid, prior, robots, budget).
    :param starts: start cells (row, col), one per robot.
    :param max_prefix: evaluate greedy prefixes up to this length (default K = robots × budget).
    """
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
    prior = prior_of(config)
    start_cells = [r * config.width + c for r, c in starts]
    k_new = config.n_robots * config.budget_moves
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


def objective_of_cells(config: EnvConfig, starts: Sequence[int], visited: Sequence[int]) -> float:
    """F(V) − F(V_0) for explicit cell indices (used by the brute-force checks)."""
    prior = prior_of(config)
    return mutual_information(prior, set(visited) | set(starts)) - mutual_information(prior, starts)
