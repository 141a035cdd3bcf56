"""The grid's Gaussian-process prior: squared-exponential kernel plus nugget, in float64.

    Σ = variance · (K_row ⊗ K_col + nugget · I),   K_row[i, k] = exp(-(i - k)² / (2 · lengthscale²))

Cell (row, col) has index ``row * width + col``. The kernel is separable on the grid, so Σ is a
Kronecker product of two 1-D kernels plus a multiple of the identity; with the eigendecompositions
K_row = Q_r diag(a) Q_rᵀ and K_col = Q_c diag(b) Q_cᵀ the prior precision is

    Λ = Σ⁻¹ = (Q_r ⊗ Q_c) diag(1 / (variance · (a ⊗ b + nugget))) (Q_r ⊗ Q_c)ᵀ,

so a column of Λ costs O(H·W·(H + W)) and no N × N matrix is ever inverted. Kernel values below
1e-100 (beyond 21 lengthscales) are stored as 0; see ``suite.gp.conditioning.TINY``.
"""

from __future__ import annotations

import numpy as np

from suite.gp.conditioning import ConditioningError, flush_tiny

#: Grids with at most this many cells keep the dense N × N prior and precision in memory.
DENSE_CELLS = 1024


class GridPrior:
    """Prior covariance and precision of the scalar field on an ``height × width`` grid.

    :param height: number of grid rows.
    :param width: number of grid columns.
    :param lengthscale: kernel lengthscale, in cell units.
    :param variance: kernel variance σ².
    :param nugget: diagonal jitter, relative to ``variance``; part of the prior.
    """

    def __init__(
        self, height: int, width: int, lengthscale: float, variance: float, nugget: float
    ) -> None:
        self.height = int(height)
        self.width = int(width)
        self.lengthscale = float(lengthscale)
        self.variance = float(variance)
        self.nugget = float(nugget)
        self.n_cells = self.height * self.width
        self.kernel_rows = _kernel_1d(self.height, self.lengthscale)
        self.kernel_cols = _kernel_1d(self.width, self.lengthscale)
        a, self._q_rows = np.linalg.eigh(self.kernel_rows)
        b, self._q_cols = np.linalg.eigh(self.kernel_cols)
        # Eigenvalues of Σ on the shared eigenbasis; a ⊗ b can carry roundoff of order 1e-16.
        self.eigenvalues = self.variance * (np.outer(a, b) + self.nugget)
        if not np.all(self.eigenvalues > 0):
            raise ConditioningError(
                f"prior covariance is not positive definite (lengthscale={self.lengthscale}, "
                f"nugget={self.nugget}); increase nugget"
            )
        self._inv_eigenvalues = 1.0 / self.eigenvalues
        self.covariance_diag = np.full(self.n_cells, self.variance * (1.0 + self.nugget))
        # diag Λ_vv = Σ_ab Q_r[i,a]² Q_c[j,b]² / λ_ab
        self.precision_diag = (
            (self._q_rows**2) @ self._inv_eigenvalues @ (self._q_cols**2).T
        ).ravel()
        self._dense_cov: np.ndarray | None = None
        self._dense_prec: np.ndarray | None = None
        if self.n_cells <= DENSE_CELLS:
            self._dense_cov = self._covariance_columns(np.arange(self.n_cells))
            self._dense_prec = self._precision_columns(np.arange(self.n_cells))
            self._dense_prec = 0.5 * (self._dense_prec + self._dense_prec.T)

    @property
    def condition_number(self) -> float:
        """cond(Σ) = λ_max / λ_min in the 2-norm (Σ is symmetric positive definite). λ_min is at
        least variance · nugget, so cond(Σ) ≤ λ_max / (variance · nugget); near that ceiling the
        prior is nearly singular and the MI values are set mostly by the nugget."""
        return float(self.eigenvalues.max() / self.eigenvalues.min())

    @property
    def log_det_covariance(self) -> float:
        """log |Σ| = Σ_ab log λ_ab."""
        return float(np.sum(np.log(self.eigenvalues)))

    def covariance(self) -> np.ndarray:
        """The dense prior covariance Σ (N × N)."""
        if self._dense_cov is not None:
            return self._dense_cov.copy()
        return self._covariance_columns(np.arange(self.n_cells))

    def precision(self) -> np.ndarray:
        """The dense prior precision Λ = Σ⁻¹ (N × N), from the Kronecker eigenbasis."""
        if self._dense_prec is not None:
            return self._dense_prec.copy()
        return self._precision_columns(np.arange(self.n_cells))

    def covariance_columns(self, cells: np.ndarray) -> np.ndarray:
        """Columns Σ[:, cells] as an ``(N, len(cells))`` array."""
        cells = np.asarray(cells, dtype=np.intp)
        if self._dense_cov is not None:
            return self._dense_cov[:, cells]
        return self._covariance_columns(cells)

    def precision_columns(self, cells: np.ndarray) -> np.ndarray:
        """Columns Λ[:, cells] as an ``(N, len(cells))`` array."""
        cells = np.asarray(cells, dtype=np.intp)
        if self._dense_prec is not None:
            return self._dense_prec[:, cells]
        return self._precision_columns(cells)

    def _covariance_columns(self, cells: np.ndarray) -> np.ndarray:
        rows, cols = np.divmod(cells, self.width)
        # Σ[(i,j),(k,l)] = variance · (K_r[i,k] K_c[j,l] + nugget δ)
        out = self.kernel_rows[:, None, rows] * self.kernel_cols[None, :, cols]
        out = flush_tiny(out.reshape(self.n_cells, len(cells)))
        out[cells, np.arange(len(cells))] += self.nugget
        return self.variance * out

    def _precision_columns(self, cells: np.ndarray, chunk: int = 256) -> np.ndarray:
        out = np.empty((self.n_cells, len(cells)))
        for start in range(0, len(cells), chunk):
            part = cells[start : start + chunk]
            rows, cols = np.divmod(part, self.width)
            # Λ[:, (k,l)] = Q_r (diag(Q_r[k]) Λ_eig diag(Q_c[l])) Q_cᵀ, one H × W map per cell
            core = (
                self._q_rows[rows, :, None]
                * self._inv_eigenvalues[None]
                * self._q_cols[cols, None, :]
            )
            maps = self._q_rows[None] @ core @ self._q_cols.T[None]
            out[:, start : start + len(part)] = maps.reshape(len(part), self.n_cells).T
        return out


def _kernel_1d(n: int, lengthscale: float) -> np.ndarray:
    d = np.arange(n, dtype=np.float64)
    k = np.exp(-((d[:, None] - d[None, :]) ** 2) / (2.0 * lengthscale**2))
    return flush_tiny(k)
