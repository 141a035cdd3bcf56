"""A certified upper bound that respects the robots' walks: the strip bound (issue 50, item 4).

The objective is f(X) = F(V_0 ∪ X) − F(V_0) over the new cells X a team visits, F(S) = I(Z_S ;
Z_{all∖S}) (``suite.bounds``). The block bound there loses in two places: it splits X over small
blocks, which drops the information neighbouring blocks share, and it lets each block hold its best
subset, a spread pattern no walk can draw. This bound narrows both.

**1. Strips, not blocks.** Cut the grid into strips of h rows (or h columns). g(Y) = f(Y) is
submodular with g(∅) = 0, so over disjoint parts g(X) ≤ Σ_i g(X ∩ S_i) (``suite.bounds``). A strip
is cut along one direction only.

**2. The chain rule along a strip, two columns back.** Inside a strip, let X_c be X's cells in
column c. Then g(X ∩ S) = Σ_c δ(X_c | V_0 ∪ X_{<c}) exactly, and by submodularity (a gain only
grows when it is conditioned on fewer cells)

    δ(X_c | V_0 ∪ X_{<c}) ≤ δ(X_c | V_0 ∪ X_{c-2} ∪ X_{c-1}),

a function of three columns' patterns, computed exactly from log-determinants of the Schur
complements of Σ and Λ on V_0. With the suite's lengthscale of one cell, cells three columns apart
correlate at e^{-4.5} ≈ 0.01, so this step gives away almost nothing.

**3. Walks have few dead ends.** Call a new cell v *low* if at most one of its 8 neighbours lies in
X ∪ V_0. A robot that first visits v from p ∈ X ∪ V_0 either ends there, or leaves v for some u:
if u is a first visit, u ≠ p and v is not low; otherwise that move visits no new cell. Distinct
low cells map to distinct such moves (the move that first leaves v), so with K = n · T moves
(8-connected, no staying) and |X| = K − (moves that visit no new cell),

    |X| + L(X) ≤ K + n,    L(X) = the number of low cells.

For any μ ≥ 0 a feasible X therefore has g(X) ≤ g(X) + μ (K + n − |X| − L(X)). Inside a strip a
cell's neighbours in other strips are not known, so they are all counted as present (free cells
only): the count L̃ ≤ L, and −μ L̃ ≥ −μ L keeps the bound valid.

**The bound.** For each strip a dynamic program over its columns, with the state the patterns of
the last two columns and the number of cells so far, maximises Σ_c [δ-term − μ · (low cells of
column c − 1)] at every cell count s; a knapsack over the strips (each strip's count capped by how
many cells the robots can reach in it, as the block bound does) combines them, and

    U(μ) = max_{s ≤ K} [H_μ(s) + μ (K + n − s)]

bounds every plan. U is convex in μ (a maximum of affine functions), so a ternary search finds a
good μ; every μ it tries is a bound, and the smallest is returned, over both orientations and every
strip offset. A slack of 1e-8 nats per window covers rounding.

**The walk bound** (``walk_bound``) is the exact solver's bound at its root (``suite.exact``):
per robot, the best walk when a step u → v earns δ_v(V_0 ∪ u)⁺, or its slots filled with the
largest gains in reach, and never more than the R largest gains. It ignores what robots share, so
it is tight where robots work apart (short walks on a large grid) and loose where they crowd; the
strip bound is the other way round. ``certified_bound`` is the smaller of the two.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from suite.bounds import _checked_starts, _schur, reachable_cells
from suite.env import EnvConfig, prior_of
from suite.exact import _remaining, _root, _slot_bound, _walk_table
from suite.gp import ConditioningError

#: strip height (rows of a strip): windows of 3 × 5 = 15 cells, 32,768 subsets each (on the
#: paper's 19×19 world, 40% team budget, it puts the rollout at 0.84–0.87 of the bound in about
#: 0.5 s a strip orientation, where 4 rows give 0.82–0.85 and 3 rows 0.80–0.83)
STRIP = 5
#: rounding slack per window (nats)
SLACK = 1e-8
#: ternary-search steps over the multiplier μ of the dead-end count (0: μ = 0 alone). On the
#: paper's world the best μ is 0 (the bound's best sets are already walk-like), and each step costs
#: two more dynamic programs; on the small ``optimality`` worlds a search of 3 steps tightens the
#: bound by up to 2%
MU_STEPS = 0


@numba.njit(cache=True)
def _subset_values(sig: np.ndarray, lam: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """g(Y) = ½ [log det Σ_YY + log det Λ_YY] for every bitmask Y over the window's cells (Σ and
    Λ already conditioned on V_0): NaN where Y holds an invalid cell, +inf where a factor is not
    positive. The subsets are walked depth first, each adding one Cholesky row to its parent's."""
    c = sig.shape[0]
    out = np.full(1 << c, np.nan)
    out[0] = 0.0
    idx = np.empty(c, dtype=np.int64)
    nxt = np.zeros(c + 1, dtype=np.int64)
    masks = np.zeros(c + 1, dtype=np.int64)
    logs = np.zeros(c + 1)
    la = np.zeros((c, c))
    lb = np.zeros((c, c))
    depth = 0
    while depth >= 0:
        b = nxt[depth]
        if b >= c:
            depth -= 1
            continue
        nxt[depth] = b + 1
        if not valid[b]:
            continue
        idx[depth] = b
        total = logs[depth]
        ok = True
        for which in range(2):
            m = sig if which == 0 else lam
            lo = la if which == 0 else lb
            d = m[b, b]
            for j in range(depth):
                s = m[b, idx[j]]
                for t in range(j):
                    s -= lo[depth, t] * lo[j, t]
                lo[depth, j] = s / lo[j, j]
                d -= lo[depth, j] * lo[depth, j]
            if d <= 0.0:
                ok = False
                break
            lo[depth, depth] = np.sqrt(d)
            total += np.log(d)
        mask = masks[depth] | (1 << b)
        if not ok:
            out[mask] = np.inf
            continue
        out[mask] = 0.5 * total
        masks[depth + 1] = mask
        logs[depth + 1] = total
        nxt[depth + 1] = b + 1
        depth += 1
    return out


@numba.njit(cache=True)
def _strip_table(
    gain: np.ndarray, low: np.ndarray, allowed: np.ndarray, k_max: int, mu: float
) -> np.ndarray:
    """The strip's dynamic program: best Σ [gain − μ · low] over its columns at each cell count.

    gain[c, p2, p1, cur]: the δ-term of column c's pattern cur given the two before it;
    low[c, p2, p1, cur]: the low cells of column c − 1 (c = W: the last column, cur empty);
    allowed[c, p]: whether pattern p uses only free cells of column c.
    """
    width, n_pat = allowed.shape
    h = 0
    while (1 << h) < n_pat:
        h += 1
    ninf = -np.inf
    val = np.full((n_pat, n_pat, k_max + 1), ninf)
    val[0, 0, 0] = 0.0
    pop = np.zeros(n_pat, dtype=np.int64)
    for p in range(n_pat):
        pop[p] = bin_count(p)
    for c in range(width):
        new = np.full((n_pat, n_pat, k_max + 1), ninf)
        for p2 in range(n_pat):
            for p1 in range(n_pat):
                row = val[p2, p1]
                first = -1
                for s in range(k_max + 1):
                    if row[s] > ninf:
                        first = s
                        break
                if first < 0:
                    continue
                for cur in range(n_pat):
                    if not allowed[c, cur]:
                        continue
                    w = gain[c, p2, p1, cur] - mu * low[c, p2, p1, cur]
                    k = pop[cur]
                    dst = new[p1, cur]
                    for s in range(first, k_max + 1 - k):
                        v = row[s]
                        if v > ninf and v + w > dst[s + k]:
                            dst[s + k] = v + w
        val = new
    out = np.full(k_max + 1, ninf)
    for p2 in range(n_pat):
        for p1 in range(n_pat):
            w = -mu * low[width, p2, p1, 0]
            for s in range(k_max + 1):
                v = val[p2, p1, s] + w
                if v > out[s]:
                    out[s] = v
    return out


@numba.njit(cache=True)
def bin_count(p: int) -> int:
    k = 0
    while p:
        k += p & 1
        p >>= 1
    return k


def _strips(config: EnvConfig, h: int, offset: int, vertical: bool) -> list[np.ndarray]:
    """The strips of one decomposition, each an (h, length) array of cell indices (−1: none)."""
    rows, cols = (config.width, config.height) if vertical else (config.height, config.width)
    out = []
    for top in range(-offset, rows, h):
        idx = np.full((h, cols), -1, dtype=np.int64)
        for i in range(h):
            r = top + i
            if 0 <= r < rows:
                line = np.arange(cols)
                idx[i] = line * config.width + r if vertical else r * config.width + line
        if (idx >= 0).any():
            out.append(idx)
    return out


def _neighbours(config: EnvConfig) -> list[np.ndarray]:
    rows, cols = np.divmod(np.arange(config.n_cells), config.width)
    out = []
    for r, c in zip(rows, cols):
        rr, cc = np.meshgrid(np.arange(r - 1, r + 2), np.arange(c - 1, c + 2), indexing="ij")
        keep = (rr >= 0) & (rr < config.height) & (cc >= 0) & (cc < config.width)
        keep &= ~((rr == r) & (cc == c))
        out.append(rr[keep] * config.width + cc[keep])
    return out


def _strip_inputs(idx, free, is_start, nbrs, sigma, lam, describe):
    """gain, low and allowed tables of one strip (see ``_strip_table``)."""
    h, width = idx.shape
    n_pat = 1 << h
    in_strip = set(int(v) for v in idx.ravel() if v >= 0)
    cell_free = np.array([[v >= 0 and free[v] for v in line] for line in idx.T])  # (W, h)
    allowed = np.zeros((width, n_pat), dtype=np.bool_)
    for c in range(width):
        for p in range(n_pat):
            allowed[c, p] = all(cell_free[c, i] or not (p >> i & 1) for i in range(h))
    # a cell's neighbours that are present whatever the strip holds: starts anywhere, and free
    # cells of other strips (counted as present: the count of low cells stays a lower bound)
    const = np.zeros((width, h), dtype=np.int64)
    for c in range(width):
        for i in range(h):
            v = idx[i, c]
            if v < 0:
                continue
            for u in nbrs[v]:
                if is_start[u] or (free[u] and int(u) not in in_strip):
                    const[c, i] += 1
    gain = np.zeros((width, n_pat, n_pat, n_pat))
    low = np.zeros((width + 1, n_pat, n_pat, n_pat))
    for c in range(width):
        cells = np.array(
            [idx[i, cc] if 0 <= cc else -1 for cc in (c - 2, c - 1, c) for i in range(h)]
        )
        valid = np.array([v >= 0 and free[v] for v in cells])
        safe = np.where(cells >= 0, cells, 0)
        values = _subset_values(
            np.ascontiguousarray(sigma[np.ix_(safe, safe)]),
            np.ascontiguousarray(lam[np.ix_(safe, safe)]),
            valid,
        )
        if np.isinf(values).any():
            raise ConditioningError(
                "strip bound: a window's conditional covariance or precision is not positive "
                f"definite ({describe}); increase nugget or reduce lengthscale"
            )
        full = values.reshape(n_pat, n_pat, n_pat)  # [cur, p1, p2] (bits: p2 low, cur high)
        full = np.transpose(full, (2, 1, 0))  # [p2, p1, cur]
        before = full[:, :, :1]
        g = np.nan_to_num(full - before, nan=-1e300) + SLACK
        gain[c] = g
    pats = np.arange(n_pat)
    bits = (pats[:, None] >> np.arange(h)[None, :]) & 1  # (n_pat, h)
    for c in range(width + 1):
        if c == 0:
            continue
        col = c - 1
        for i in range(h):
            if idx[i, col] < 0 or not free[idx[i, col]]:
                continue
            near = [i - 1, i, i + 1]
            near = [j for j in near if 0 <= j < h]
            side = [j for j in (i - 1, i + 1) if 0 <= j < h]
            n2 = bits[:, near].sum(1) if col - 1 >= 0 else np.zeros(n_pat, dtype=np.int64)
            n1 = bits[:, side].sum(1)
            n0 = bits[:, near].sum(1) if c < width else np.zeros(n_pat, dtype=np.int64)
            deg = const[col, i] + n2[:, None, None] + n1[None, :, None] + n0[None, None, :]
            here = bits[:, i][None, :, None].astype(bool)
            low[c] += (here & (deg <= 1)).astype(np.float64)
    return gain, low, allowed


def _combined(strips: list, mu: float, k_max: int, allowance: int) -> float:
    """U(μ): the strips' tables combined by a knapsack over cell counts (each capped), plus
    μ · (K + n − s) (``allowance`` = K + n), maximised over the count s."""
    total = np.full(k_max + 1, -np.inf)
    total[0] = 0.0
    for (gain, low, allowed), cap in strips:
        t = _strip_table(gain, low, allowed, k_max, mu)
        t[cap + 1 :] = -np.inf
        new = np.full(k_max + 1, -np.inf)
        for s in np.flatnonzero(np.isfinite(t)):
            new[s:] = np.maximum(new[s:], total[: k_max + 1 - s] + t[s])
        total = new
    counts = np.arange(k_max + 1)
    return float(np.max(total + mu * (allowance - counts)))


def strip_bound(
    config: EnvConfig,
    starts: Sequence[tuple[int, int]] | None = None,
    height: int = STRIP,
    mu_steps: int = MU_STEPS,
    orientations: Sequence[bool] = (False, True),
    offsets: Sequence[int] | None = None,
) -> float:
    """Certified upper bound on F(V_T) − F(V_0) from ``starts`` (the module's docstring).

    :param height: rows (or columns) of a strip, 1–5.
    :param mu_steps: ternary-search steps over the dead-end multiplier (0: μ = 0 only).
    :param orientations: False for horizontal strips, True for vertical ones.
    :param offsets: the strip offsets tried, each in [0, height) (default 0 alone: other offsets
        moved the paper world's bound by under 0.1 nat).
    """
    starts = _checked_starts(config, starts)
    if not (isinstance(height, int) and 1 <= height <= 5):
        raise ValueError(f"height must be an integer in [1, 5], got {height!r}")
    if not (isinstance(mu_steps, int) and mu_steps >= 0):
        raise ValueError(f"mu_steps must be an integer ≥ 0, got {mu_steps!r}")
    offsets = (0,) if offsets is None else tuple(offsets)
    if not offsets or any(not (isinstance(o, int) and 0 <= o < height) for o in offsets):
        raise ValueError(f"offsets must lie in [0, {height}), got {offsets!r}")
    if not orientations:
        raise ValueError("orientations: give at least one (False: rows, True: columns)")
    prior = prior_of(config)
    start_cells = np.array([r * config.width + c for r, c in starts], dtype=np.intp)
    moves = config.budget_moves
    n = config.n_robots
    k_new = n * moves
    free = reachable_cells(config, starts)
    free[start_cells] = False
    if k_new == 0 or not free.any():
        return 0.0
    is_start = np.zeros(config.n_cells, dtype=bool)
    is_start[start_cells] = True
    sigma = _schur(prior.covariance(), start_cells)
    lam = _schur(prior.precision(), start_cells)
    nbrs = _neighbours(config)
    rows, cols = np.divmod(np.arange(config.n_cells), config.width)
    describe = f"lengthscale={config.lengthscale}, nugget={config.nugget}"
    k_max = min(k_new, int(free.sum()))
    best = np.inf
    for vertical in orientations:
        for offset in offsets:
            strips = []
            for idx in _strips(config, height, offset, vertical):
                cells = idx[idx >= 0]
                cells = cells[free[cells]]
                if len(cells) == 0:
                    continue
                dist = np.array(
                    [np.maximum(np.abs(rows[cells] - r), np.abs(cols[cells] - c)).min()
                     for r, c in starts]
                )  # fmt: skip
                cap = min(len(cells), int(np.maximum(moves - dist + 1, 0).sum()), k_max)
                strips.append((_strip_inputs(idx, free, is_start, nbrs, sigma, lam, describe), cap))

            def bound(mu: float, strips=strips) -> float:
                return _combined(strips, mu, k_max, k_new + n)

            lo_mu, hi_mu = 0.0, 2.0  # nats a cell: above every single-cell gain of these worlds
            seen = {0.0: bound(0.0)}
            for _ in range(mu_steps):
                a = lo_mu + (hi_mu - lo_mu) / 3
                b = hi_mu - (hi_mu - lo_mu) / 3
                for m in (a, b):
                    if m not in seen:
                        seen[m] = bound(m)
                if seen[a] <= seen[b]:
                    hi_mu = b
                else:
                    lo_mu = a
            best = min(best, min(seen.values()))
    return best


def walk_bound(config: EnvConfig, starts: Sequence[tuple[int, int]] | None = None) -> float:
    """The exact solver's root bound on F(V_T) − F(V_0) (the module's docstring), from the
    compiled pieces its search calls."""
    starts = _checked_starts(config, starts)
    cells, sig, lamm, nb, rows, cols, start_idx, w0, lw0, s, lam = _root(config, starts)
    n, moves = config.n_robots, config.budget_moves
    m = len(cells)
    visited = np.zeros(m, dtype=np.bool_)
    visited[start_idx] = True
    left = np.zeros(n, dtype=np.int64)
    _remaining(0, n, moves, left)
    reach = int(left.max())
    dp = np.zeros((moves + 9, m))
    if reach >= 2:
        _walk_table(
            0, sig, lamm, nb, s[None], lam[None], np.arange(m, dtype=np.int64)[None, :],
            np.array([m]), visited, w0, lw0, len(w0), reach, np.zeros(m, dtype=np.int64), dp,
        )  # fmt: skip
    else:
        dp[:] = 1e300  # no walk table: the slots and the top gains bound alone
    product = s * lam
    gains = np.where(~visited & (product > 1.0), 0.5 * np.log(np.maximum(product, 1e-300)), -1.0)
    keep = np.flatnonzero(gains > 0)
    order = keep[np.argsort(-gains[keep], kind="stable")].astype(np.int64)
    walk = np.array([dp[left[j], start_idx[j]] for j in range(n)])
    used = np.zeros(m, dtype=np.bool_)
    return float(
        _slot_bound(
            gains[order], order, len(order), -1, rows, cols, start_idx.copy(), left, used, walk
        )
    )


def certified_bound(
    config: EnvConfig, starts: Sequence[tuple[int, int]] | None = None
) -> dict[str, float]:
    """The strip and walk bounds of one episode's start cells, and the smaller of them
    (``certified_bound``)."""
    strip = strip_bound(config, starts)
    walk = walk_bound(config, starts)
    return {"certified_bound": min(strip, walk), "strip_bound": strip, "walk_bound": walk}
