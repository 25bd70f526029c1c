"""The Satoh–Fujimoto cost (Eq. 21), its time filters (Eqs. 19-20), the foot-scuffing penalty
(Eqs. 18, 23), the partial gradients of Eq. 22 and the time reversal R (Eq. 4), on sampled signals.

Two readings of the printed formulas, both checked against the paper's Fig. 3 and its intent:
- Eq. 20 prints ν2 = ½(1 - cos(π (t0 + t1 - 2t) / (2Δt̄))): that is 0 at mid-period and 1 at the
  window's edges, where it then jumps to 0. Fig. 3 shows a smooth bump centred on mid-period, which
  is ½(1 + cos(...)); that is the default (``nu2_printed=True`` gives the printed form).
- Eq. 18 defines F(h) on 0 <= h <= h_d only; below the ground its cubic turns back (F = 0 again at
  h = -h_d), which would pull a buried toe further down. F is continued linearly below h = 0
  (F = h - h_d, the C¹ continuation: F'(0) = 1), so a toe under the ground is always pushed up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pinbiped import PinbipedError


def reverse(signal: np.ndarray) -> np.ndarray:
    """Time reversal R on a uniform grid over [t0, t1] (Eq. 4): sample k <- sample N - k."""
    return signal[::-1].copy()


def trapezoid_weights(t: np.ndarray) -> np.ndarray:
    """Quadrature weights [s] of the trapezoid rule on the grid t (the L2 inner product)."""
    w = np.zeros_like(t)
    dt = np.diff(t)
    w[:-1] += 0.5 * dt
    w[1:] += 0.5 * dt
    return w


def nu1(t: np.ndarray, t1: float, dt_end: float) -> np.ndarray:
    """Eq. 19: 0 before t1 - Δt, then a half-cosine ramp to 1 at t1 (Δt = ``dt_end`` [s])."""
    out = np.zeros_like(t)
    on = t >= t1 - dt_end
    out[on] = 0.5 * (1.0 - np.cos((dt_end - t1 + t[on]) / dt_end * np.pi))
    return out


def nu2(t: np.ndarray, t0: float, t1: float, dt_mid: float, printed: bool = False) -> np.ndarray:
    """Eq. 20 on the window mid-period ± Δt̄ (``dt_mid`` [s]): a cosine bump (see the module note)."""
    out = np.zeros_like(t)
    mid = 0.5 * (t0 + t1)
    on = np.abs(t - mid) <= dt_mid
    c = np.cos((t0 + t1 - 2.0 * t[on]) / (2.0 * dt_mid) * np.pi)
    out[on] = 0.5 * (1.0 - c) if printed else 0.5 * (1.0 + c)
    return out


def penalty(h: np.ndarray, h_d: float) -> np.ndarray:
    """F(h) of Eq. 18 [m]: -(h - h_d)²(h + h_d)/h_d² on [0, h_d], 0 above, h - h_d below 0."""
    h = np.asarray(h, dtype=float)
    F = -((h - h_d) ** 2) * (h + h_d) / h_d**2
    return np.where(h > h_d, 0.0, np.where(h < 0.0, h - h_d, F))


def penalty_slope(h: np.ndarray, h_d: float) -> np.ndarray:
    """dF/dh of Eq. 23 (1 below the ground, the continuation's slope)."""
    h = np.asarray(h, dtype=float)
    dF = -(h - h_d) * (3.0 * h + h_d) / h_d**2
    return np.where(h > h_d, 0.0, np.where(h < 0.0, 1.0, dF))


@dataclass(frozen=True)
class CostWeights:
    """Weights and design parameters of Eq. 21. lam_y, lam_u: diagonals of Λ_y [1/(rad² s)] and
    Λ_ū [1/(N² m² s)]; lam_h: λ_h [1/(m² s)]; h_d: reference toe height [m]; dt_end: Δt of ν1 [s];
    dt_mid: Δt̄ of ν2 [s]; nu2_printed: use Eq. 20 as printed."""

    lam_y: tuple[float, ...]
    lam_u: tuple[float, ...]
    lam_h: float
    h_d: float
    dt_end: float
    dt_mid: float
    nu2_printed: bool = False

    def __post_init__(self):
        """Every field checked (one PinbipedError naming it) and held in its working type."""
        from pinbiped import validate as check

        for name in ("lam_y", "lam_u"):
            w = check.array(f"{name} (one weight per joint)", getattr(self, name), (None,))
            if w.min() < 0:
                raise PinbipedError(f"{name} must hold weights >= 0, got {w.tolist()}")
            object.__setattr__(self, name, tuple(w.tolist()))
        object.__setattr__(self, "lam_h", check.number("lam_h", self.lam_h, 0.0))
        object.__setattr__(self, "h_d", check.number("h_d [m]", self.h_d))
        for name in ("dt_end", "dt_mid"):
            object.__setattr__(self, name, check.number(f"{name} [s]", getattr(self, name), 0.0, lo_open=True))
        check.flag(self.nu2_printed, "nu2_printed")


class Cost:
    """Γ̂(ū, y) of Eq. 21 and its partial gradients (Eq. 22) on a sample grid ``t`` [s].

    ``toe_height(y)`` and ``toe_gradient(y)`` give h(y) [m] and ∂h/∂y [m/rad] per sample (from the
    robot's frames; Eq. 17 is their closed form for the kneed biped).
    """

    def __init__(self, t: np.ndarray, weights: CostWeights, toe_height, toe_gradient):
        self.t = t
        self.w = weights
        t0, t1 = float(t[0]), float(t[-1])
        self.quad = trapezoid_weights(t)
        self.nu1 = nu1(t, t1, weights.dt_end)
        self.nu2 = nu2(t, t0, t1, weights.dt_mid, weights.nu2_printed)
        self.lam_y = np.asarray(weights.lam_y, dtype=float)
        self.lam_u = np.asarray(weights.lam_u, dtype=float)
        # the integrands' sample weights, multiplied once
        self._w_per, self._w_clr = self.quad * self.nu1, self.quad * weights.lam_h * self.nu2
        self._g_per, self._g_clr = self.nu1[:, None] * self.lam_y, weights.lam_h * self.nu2  # and the gradient's
        self.toe_height, self.toe_gradient = toe_height, toe_gradient

    def reference(self, dy_minus: np.ndarray, y_minus: np.ndarray) -> np.ndarray:
        """y_d(t) = ẏ_d⁻ (t - t1) + y_d⁻ (Eqs. 16, 32), samples (N+1, n)."""
        return (self.t - self.t[-1])[:, None] * dy_minus + y_minus

    def terms(self, ubar: np.ndarray, y: np.ndarray, y_d: np.ndarray, h: np.ndarray | None = None) -> dict:
        """The three integrals of Eq. 21: 'periodic', 'clearance', 'input' (and their 'total').
        ``h``: the toe heights [m] at the samples when known (an experiment's own), else h(y)."""
        e = y - y_d
        F = penalty(self.toe_height(y) if h is None else h, self.w.h_d)
        per = 0.5 * float(self._w_per @ ((e * e) @ self.lam_y))
        clr = 0.5 * float(self._w_clr @ (F * F))
        inp = 0.5 * float(self.quad @ ((ubar * ubar) @ self.lam_u))
        return {"periodic": per, "clearance": clr, "input": inp, "total": per + clr + inp}

    def grad_y(self, y: np.ndarray, y_d: np.ndarray, h: np.ndarray | None = None) -> np.ndarray:
        """∂_y Γ̂ (Eq. 22): ν1 Λ_y (y - y_d) + λ_h ν2 F dF/dh (∂h/∂y)ᵀ, samples (N+1, n); ``h`` as
        in ``terms``."""
        h = self.toe_height(y) if h is None else h
        w = self._g_clr * penalty(h, self.w.h_d) * penalty_slope(h, self.w.h_d)
        g = self._g_per * (y - y_d)
        on = np.flatnonzero(w)  # the clearance acts here (ν2's window, the toe below h_d)
        if on.size:
            g[on] += w[on, None] * self.toe_gradient(y[on])
        return g

    def grad_u(self, ubar: np.ndarray) -> np.ndarray:
        """∂_ū Γ̂ = Λ_ū ū."""
        return self.lam_u * ubar
