"""Hao, Fujimoto & Hayakawa: on-demand LQ-optimal gaits by the double generating function method.

The single-support dynamics, linearised about an equilibrium with Pinocchio's analytical ABA
derivatives in the paper's coordinates (the robot's view), give ẋ = A x + B u with u the torques of
the actuated joints of the pinned model (the ankle first: for the compass, Hao's (u1, u2)). The
coefficients of the generating functions S3f, S3b (Eqs. 15-18) are integrated once on [0, T];
Eq. 21 then gives the optimal state and input for any boundary conditions and any step time
t_f - t_0 <= T with a few small batched linear solves.

Two readings of the printed equations: Eq. 15/17 print B R Bᵀ where the derivation from
H = ½xᵀQx + λᵀAx - ½λᵀBR⁻¹Bᵀλ (Eq. 7) needs B R⁻¹ Bᵀ (with R = diag(10, 1) they differ); and Eq. 21
(garbled in print) is x = -Z3f λ - Y3f x0, u = -R⁻¹Bᵀλ with [Z3b(t_f - t) - Z3f(t - t0)] λ =
Y3f(t - t0) x0 - Y3b(t_f - t) x_tf, which is what equating Eqs. 10 and 11 gives.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg
from scipy.integrate import solve_ivp

from pinbiped import Biped, PinbipedError
from pinbiped.impact import impact


# ---------------------------------------------------------------------- linearisation
def input_matrix(biped: Biped, contact: int) -> np.ndarray:
    """Joint torques = S u: the columns pick the actuated joints of the pinned model."""
    act = biped.contacts[contact].actuated
    return np.eye(act.size)[:, act > 0]


def linearize(biped: Biped, contact: int = 0, x_eq=None, u_eq=None) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the single-support dynamics about (x_eq, u_eq), x in paper coordinates.

    From ``pinocchio.computeABADerivatives``; default x_eq = 0 (upright, at rest), u_eq = 0.
    PinbipedError if (x_eq, u_eq) is not an equilibrium.
    """
    cm = biped.contacts[contact]
    n = biped.nq
    Sact = input_matrix(biped, contact)
    x_eq = np.zeros(2 * n) if x_eq is None else np.asarray(x_eq, dtype=float)
    u_eq = np.zeros(Sact.shape[1]) if u_eq is None else np.asarray(u_eq, dtype=float)
    q, v = biped.from_view(contact, x_eq)
    tau = Sact @ u_eq
    a = pin.aba(cm.model, cm.data, q, v, tau)
    if np.abs(a).max() > 1e-9 or np.abs(v).max() > 0:
        raise PinbipedError(f"x_eq, u_eq is not an equilibrium (accelerations {np.round(a, 6).tolist()}); give u_eq")
    pin.computeABADerivatives(cm.model, cm.data, q, v, tau)
    Minv = cm.data.Minv.copy()
    lower = np.tril_indices(n, -1)
    Minv[lower] = Minv.T[lower]
    V = cm.view_P
    Vinv = np.linalg.inv(V)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = V @ cm.data.ddq_dq @ Vinv
    A[n:, n:] = V @ cm.data.ddq_dv @ Vinv
    B = np.zeros((2 * n, Sact.shape[1]))
    B[n:] = V @ Minv @ Sact
    return A, B


# ---------------------------------------------------------------------- generating functions
class GeneratingFunctions:
    """Z3f, Y3f, Z3b, Y3b of Theorem 1 on [0, T], integrated once (Radau, rtol 1e-12), kept on a
    grid with their derivatives for cubic Hermite interpolation. ``integrations`` counts ODE solves."""

    def __init__(self, A, B, Q, R, T: float, n_grid: int = 4001, rtol: float = 1e-12, atol: float = 1e-14):
        self.A, self.B, self.Q, self.R = (np.asarray(M, dtype=float) for M in (A, B, Q, R))
        n, m = self.B.shape
        if self.A.shape != (n, n) or self.Q.shape != (n, n) or self.R.shape != (m, m):
            raise PinbipedError(f"LQ problem dimensions disagree: A {self.A.shape}, B {self.B.shape}, Q {self.Q.shape}, R {self.R.shape}")
        if np.linalg.eigvalsh(self.R).min() <= 0:
            raise PinbipedError("R must be positive definite")
        if not (T > 0 and math.isfinite(T)):
            raise PinbipedError(f"horizon T must be positive, got {T}")
        self.n, self.m, self.T = n, m, float(T)
        self.Rinv = np.linalg.inv(self.R)
        self.BRB = self.B @ self.Rinv @ self.B.T
        self._RinvBt_T = (self.Rinv @ self.B.T).T
        self.integrations = 0
        t0 = time.perf_counter()
        self._integrate(n_grid, rtol, atol)
        self.precompute_seconds = time.perf_counter() - t0

    def _rhs(self, s, y):
        n = self.n
        Zf, Yf, Zb, Yb = y.reshape(4, n, n)
        A, Q = self.A, self.Q
        dZf = Zf.T @ A.T + A @ Zf - Zf.T @ Q @ Zf + self.BRB  # Eq. 15 (with R^-1)
        dYf = (A - Zf.T @ Q) @ Yf  # Eq. 16
        dZb = -Zb.T @ A.T - A @ Zb + Zb.T @ Q @ Zb - self.BRB  # Eq. 17 (with R^-1)
        dYb = (-A + Zb.T @ Q) @ Yb  # Eq. 18
        return np.concatenate([dZf.ravel(), dYf.ravel(), dZb.ravel(), dYb.ravel()])

    def _integrate(self, n_grid, rtol, atol):
        n = self.n
        I = np.eye(n)
        y0 = np.concatenate([np.zeros(n * n), -I.ravel(), np.zeros(n * n), -I.ravel()])  # Eqs. 19-20
        sol = solve_ivp(self._rhs, (0.0, self.T), y0, method="Radau", rtol=rtol, atol=atol, dense_output=True)
        self.integrations += 1
        if not sol.success:
            raise PinbipedError(f"generating-function ODEs failed: {sol.message}")
        self.grid = np.linspace(0.0, self.T, n_grid)
        Y = sol.sol(self.grid).T
        dY = np.array([self._rhs(s, y) for s, y in zip(self.grid, Y)])
        self.h = self.grid[1] - self.grid[0]
        self.solution = sol
        # cubic Hermite on each grid interval as polynomial coefficients in the local s in [0, 1]:
        # value = c0 + s c1 + s² c2 + s³ c3, forward pair (Z3f, Y3f) and backward pair (Z3b, Y3b)
        y0, y1 = Y[:-1].reshape(-1, 2, 2, n, n), Y[1:].reshape(-1, 2, 2, n, n)
        d0, d1 = dY[:-1].reshape(-1, 2, 2, n, n) * self.h, dY[1:].reshape(-1, 2, 2, n, n) * self.h
        poly = np.stack([y0, d0, 3 * (y1 - y0) - 2 * d0 - d1, 2 * (y0 - y1) + d0 + d1], axis=1)  # (k, 4, pair, 2, n, n)
        # coefficient-major tables, one per pair: (4 coefficients, intervals, Z/Y, n, n)
        self._poly_f = np.ascontiguousarray(poly[:, :, 0].transpose(1, 0, 2, 3, 4))
        self._poly_b = np.ascontiguousarray(poly[:, :, 1].transpose(1, 0, 2, 3, 4))

    def _interp(self, table: np.ndarray, s: np.ndarray) -> np.ndarray:
        """(Z, Y) of one pair at elapsed times s: (len(s), 2, n, n), cubic Hermite."""
        if s.size and (s.min() < -1e-12 or s.max() > self.T + 1e-12):
            raise PinbipedError(f"time outside the precomputed horizon [0, {self.T}] s")
        x = np.clip(s, 0.0, self.T) * (1.0 / self.h)
        k = np.minimum(x.astype(np.intp), table.shape[1] - 1)
        u = (x - k)[:, None, None, None]
        c = table[:, k]
        out = c[3] * u
        out += c[2]
        out *= u
        out += c[1]
        out *= u
        out += c[0]
        return out

    def _pairs(self, t, t0, tf):
        """Z3f, Y3f at t - t0 and Z3b, Y3b at tf - t."""
        F = self._interp(self._poly_f, t - t0)
        Bk = self._interp(self._poly_b, tf - t)
        return F[:, 0], F[:, 1], Bk[:, 0], Bk[:, 1]

    def coefficients(self, s) -> np.ndarray:
        """(len(s), 4, n, n): Z3f, Y3f, Z3b, Y3b at elapsed times s in [0, T]."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return np.concatenate([self._interp(self._poly_f, s), self._interp(self._poly_b, s)], axis=1)

    def trajectory(self, x0, xf, t0: float, tf: float, t) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 21: optimal states (len(t), n) and inputs (len(t), m) on [t0, tf] for x(t0) = x0,
        x(tf) = xf. Needs 0 < tf - t0 <= T; PinbipedError if [Z3b - Z3f] is singular."""
        x0, xf, t = np.asarray(x0, dtype=float), np.asarray(xf, dtype=float), np.atleast_1d(np.asarray(t, dtype=float))
        if not (0 < tf - t0 <= self.T + 1e-12):
            raise PinbipedError(f"step time {tf - t0:.6g} s must be in (0, T = {self.T}] s")
        Zf, Yf, Zb, Yb = self._pairs(np.clip(t, t0, tf), t0, tf)
        rhs = Yf @ x0 - Yb @ xf
        try:
            lam = np.linalg.solve(Zb - Zf, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            raise PinbipedError("[Z3b - Z3f] is singular: the step time or weights make the problem ill-posed") from None
        if not np.all(np.isfinite(lam)) or np.abs(lam).max() > 1e12:
            raise PinbipedError("[Z3b - Z3f] is singular: the step time or weights make the problem ill-posed")
        x = -(Zf @ lam[..., None])[..., 0] - Yf @ x0
        u = -(lam @ self._RinvBt_T)
        return x, u

    def costate(self, x0, xf, t0, tf, t) -> np.ndarray:
        """λ(t) of the same solution (for checks of the Hamiltonian equations)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        Zf, Yf, Zb, Yb = self._pairs(np.clip(t, t0, tf), t0, tf)
        return np.linalg.solve(Zb - Zf, (Yf @ np.asarray(x0) - Yb @ np.asarray(xf))[..., None])[..., 0]


def tpbvp_expm(A, B, Q, R, x0, xf, t0, tf, t) -> tuple[np.ndarray, np.ndarray]:
    """The same TPBVP solved independently with the Hamiltonian matrix exponential."""
    n = A.shape[0]
    BRB = B @ np.linalg.solve(R, B.T)
    H = np.block([[A, -BRB], [-Q, -A.T]])
    Phi = scipy.linalg.expm(H * (tf - t0))
    lam0 = np.linalg.solve(Phi[:n, n:], np.asarray(xf) - Phi[:n, :n] @ np.asarray(x0))
    z0 = np.concatenate([x0, lam0])
    Z = np.array([scipy.linalg.expm(H * (s - t0)) @ z0 for s in np.atleast_1d(t)])
    return Z[:, :n], -(Z[:, n:] @ np.linalg.solve(R, B.T).T)


def cost(Q, R, t, x, u) -> float:
    """J of Eq. 2 by the trapezoidal rule."""
    from scipy.integrate import trapezoid

    integrand = np.einsum("ti,ij,tj->t", x, Q, x) + np.einsum("ti,ij,tj->t", u, R, u)
    return 0.5 * float(trapezoid(integrand, t))


# ---------------------------------------------------------------------- multi-step plans
@dataclass(frozen=True)
class StepTarget:
    """One step of a plan: terminal state x_f (paper coordinates, just before touchdown) and step
    time [s]. ``impact``: the step ends in a touchdown (False for a final stop)."""

    xf: tuple[float, ...]
    duration: float
    impact: bool = True


@dataclass(frozen=True)
class PlannedStep:
    """A step of an optimal plan: its stance contact, times t0, tf [s], boundary states x0, xf
    (paper coordinates), and the post-impact state x_next that starts the next step."""

    contact: int
    t0: float
    tf: float
    x0: np.ndarray
    xf: np.ndarray
    x_next: np.ndarray | None


def paper_plan() -> tuple[np.ndarray, list[StepTarget]]:
    """Hao et al. Eqs. 38-41: start at rest, 3 steps of 1.0 s, 4 of 0.8 s, step 4 twice as long."""
    a = (0.1, -0.1, 0.4, -0.4)
    b = (0.2, -0.2, 0.8, -0.8)
    steps = [StepTarget(a, 1.0), StepTarget(a, 1.0), StepTarget(a, 1.0), StepTarget(b, 0.8), StepTarget(b, 0.8),
             StepTarget(b, 0.8), StepTarget((0.0, 0.0, 0.0, 0.0), 0.8, impact=False)]
    return np.zeros(4), steps


def plan(biped: Biped, x_start, steps: list[StepTarget], contact: int = 0) -> list[PlannedStep]:
    """Boundary conditions of every step: each step starts from the previous terminal state
    through the project's impact map and relabelling."""
    out = []
    x0 = np.asarray(x_start, dtype=float)
    t = 0.0
    c = contact
    for k, st in enumerate(steps):
        xf = np.asarray(st.xf, dtype=float)
        x_next, c_next = None, c
        if st.impact:
            c_next = biped.contacts[c].others[0]
            q, v = biped.from_view(c, xf)
            res = impact(biped, c, c_next, q, v)
            if not res.valid:
                raise PinbipedError(f"step {k + 1}: terminal state {xf.tolist()} gives an invalid impact ({res.reason})")
            x_next = biped.to_view(c_next, res.q_post, res.v_post)
        out.append(PlannedStep(c, t, t + st.duration, x0, xf, x_next))
        t += st.duration
        if x_next is not None:
            x0, c = x_next, c_next
    return out


class DGFTracker:
    """Eq. 30 on the nonlinear robot: u = Kθ (θ_ref - θ) + Kθ̇ (θ̇_ref - θ̇) + u_ref, the reference
    of step k being the DGF solution of the plan's step k, timed from the real touchdown."""

    def __init__(self, biped: Biped, gf: GeneratingFunctions, steps: list[PlannedStep], Kp, Kd):
        self.biped, self.gf, self.steps = biped, gf, steps
        self.Kp, self.Kd = np.diag(Kp), np.diag(Kd)
        self.S = [input_matrix(biped, c) for c in range(len(biped.contacts))]

    def reference(self, k: int, s) -> tuple[np.ndarray, np.ndarray]:
        """(x_ref, u_ref) of step k at times s [s] since the step began (held after its end)."""
        st = self.steps[min(k, len(self.steps) - 1)]
        s = np.clip(np.atleast_1d(s), 0.0, st.tf - st.t0)
        return self.gf.trajectory(st.x0, st.xf, 0.0, st.tf - st.t0, s)

    def torque(self, t, q, v, phase):
        tau = np.empty_like(v)
        n = self.biped.nq
        for j in range(q.shape[1]):
            c = int(phase.contact[j])
            x = self.biped.to_view(c, q[:, j], v[:, j])
            xr, ur = self.reference(int(phase.step[j]), phase.t_step[j])
            u = self.Kp @ (xr[0, :n] - x[:n]) + self.Kd @ (xr[0, n:] - x[n:]) + ur[0]
            tau[:, j] = self.S[c] @ u
        return tau

    def on_impact(self, robot, event):
        pass
