"""Regularised recursive least squares with a forgetting factor (Satoh & Fujimoto Eq. 30, after
Benesty et al.): Φ minimises Σ_k ρ^(i-k) |Y_k - Φ X_k|² + α tr(Φ Φᵀ) recursively,

    W_i = ρ W_(i-1) + X_i X_iᵀ,   Φ_i = Φ_(i-1) + (Y_i - Φ_(i-1) X_i) X_iᵀ (W_i + α I)⁻¹,

from W_0 = 0, Φ_0 = 0.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgesv

from pinbiped import PinbipedError


class RLS:
    """Estimate of Φ (rows ``n_out``, columns ``n_in``); ``rho`` in (0, 1], ``alpha`` > 0."""

    def __init__(self, n_out: int, n_in: int, rho: float, alpha: float):
        if not (0.0 < rho <= 1.0):
            raise PinbipedError(f"forgetting factor rho must be in (0, 1], got {rho}")
        if not alpha > 0.0:
            raise PinbipedError(f"regularisation alpha must be positive, got {alpha}")
        self.rho, self.alpha = float(rho), float(alpha)
        self.W = np.zeros((n_in, n_in))
        self.Phi = np.zeros((n_out, n_in))
        self.count = 0
        self._alpha_I = self.alpha * np.eye(n_in)

    def update(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Add one sample (X (n_in,), Y (n_out,)); returns the new Φ."""
        X, Y = np.asarray(X, dtype=float), np.asarray(Y, dtype=float)
        if not np.isfinite(X.sum() + Y.sum()):  # a NaN or an infinity anywhere
            raise PinbipedError("RLS sample has a non-finite entry")
        self.W = self.rho * self.W + X[:, None] * X
        gain = dgesv(self.W + self._alpha_I, X)[2]  # (W + αI)⁻¹ X (W symmetric; LAPACK's LU, as numpy's solve)
        self.Phi = self.Phi + (Y - self.Phi @ X)[:, None] * gain
        self.count += 1
        return self.Phi

    def state(self) -> dict:
        """Arrays to checkpoint."""
        return {"W": self.W.copy(), "Phi": self.Phi.copy(), "count": np.array(self.count)}

    def restore(self, state: dict) -> None:
        """Continue from ``state()``."""
        self.W, self.Phi, self.count = np.array(state["W"]), np.array(state["Phi"]), int(state["count"])
