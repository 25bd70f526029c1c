"""Closed-loop walking of a ``PoweredGait`` (``controllers.gait_opt``) on the hybrid simulator.

Per robot column the law is an input–output linearisation (computed torque) of the outputs
y = q_a - h_d(s), q_a the actuated pinned joints, h_d their reference as a function of a phase
variable s, driven to ÿ = -K_p y - K_d ẏ (K_p = ω², K_d = 2 ζ ω, ω a multiple of sqrt(g/l)):

- fully actuated (an ankle torque on a sole, every joint a motor): s = t/T, time since the step
  began over the planned step time; the law is computed torque on the timed reference
  (q_d, v_d, a_d)(t).
- underactuated (a point foot, or no ankle motor): s = (x_hip(q) - x_hip,0) / (x_hip,T -
  x_hip,0), the hip's x relative to the stance contact normalised over the planned step (the
  optimiser keeps it increasing), the hybrid-zero-dynamics construction of Westervelt, Grizzle
  et al.: the actuated joints follow h_d(s), the unactuated one moves as the dynamics say.

h_d is a degree-7 interpolating spline through the plan's grid points (knots and midpoints; its end
slopes and curvatures the plan's: dh/ds = v/ṡ, d²h/ds² = (a - dh/ds s̈)/ṡ²), C⁶ so that the adaptive
integrator is not held back by kinks of the reference. Past s = 1 (the foot not yet down) the
reference goes on along its end's second-order Taylor polynomial, so the swing foot keeps
descending to the ground (holding the end posture would stop it above the ground); before s = 0
likewise. Touchdowns are the simulator's own guard.

Gains: the law is exact linearisation, so they are those of the outputs' error, robot-independent
once scaled by the pendulum rate: ω = 8 sqrt(g/l) (l the leg length: 25 rad/s on the kneed biped,
40 on Bolt), critically damped; the torques are not clipped (the plan keeps them within the limits
and the closed loop stays on the plan).
"""

from __future__ import annotations

import bisect
import math

import numpy as np
import pinocchio as pin

from pinbiped import Biped, Controller, PinbipedError, validate
from pinbiped.planar import PlanarPoints


def hermite(t_nodes: np.ndarray, Y: np.ndarray, dY: np.ndarray, t) -> np.ndarray:
    """Cubic Hermite interpolation of rows Y (K, m) with slopes dY at nodes t_nodes (K,), at t (S,)."""
    t = np.atleast_1d(np.asarray(t, float))
    k = np.clip(np.searchsorted(t_nodes, t) - 1, 0, len(t_nodes) - 2)
    h = t_nodes[k + 1] - t_nodes[k]
    u = ((t - t_nodes[k]) / h)[:, None]
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    return h00 * Y[k] + h10 * h[:, None] * dY[k] + h01 * Y[k + 1] + h11 * h[:, None] * dY[k + 1]


class SmoothTable:
    """y(s) through the plan's grid points: an interpolating spline of degree 7 (C⁶; its end slopes
    and curvatures the plan's, the third derivative by a difference), kept as local Taylor
    coefficients per interval. Smoothness matters: the adaptive integrator shrinks its step at every
    kink of the closed loop's right-hand side, and a C² table (quintic Hermite) has one per grid
    point. Outside [s_0, s_K] the end's second-order Taylor polynomial continues it."""

    DEGREE = 7

    def __init__(self, s: np.ndarray, Y: np.ndarray, D1: np.ndarray, D2: np.ndarray):
        from scipy.interpolate import make_interp_spline

        s = np.asarray(s, float)
        if np.any(np.diff(s) <= 0):
            raise PinbipedError("gait reference: the phase variable does not increase along the step")
        Y, D1, D2 = np.asarray(Y, float), np.asarray(D1, float), np.asarray(D2, float)
        k = self.DEGREE
        d3a = (D2[1] - D2[0]) / (s[1] - s[0])
        d3b = (D2[-1] - D2[-2]) / (s[-1] - s[-2])
        spl = make_interp_spline(s, Y, k=k, bc_type=([(1, D1[0]), (2, D2[0]), (3, d3a)], [(1, D1[-1]), (2, D2[-1]), (3, d3b)]))
        x = np.unique(spl.t[k:-k])
        self.x = x
        self._list = x.tolist()
        fact = np.cumprod(np.r_[1.0, np.arange(1, k + 1)])
        self.C = np.stack([spl.derivative(j)(x[:-1]) / fact[j] if j else spl(x[:-1]) for j in range(k + 1)], axis=1)  # (intervals, k+1, m)
        self.ends = [(s[0], Y[0], D1[0], D2[0]), (s[-1], Y[-1], D1[-1], D2[-1])]
        j = np.arange(k + 1)
        self._j = j

    def __call__(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = self.x
        if s < x[0] or s > x[-1]:
            s0, y0, d1, d2 = self.ends[0 if s < x[0] else 1]
            ds = s - s0
            return y0 + d1 * ds + 0.5 * d2 * ds * ds, d1 + d2 * ds, d2.copy()
        i = min(max(bisect.bisect_right(self._list, s) - 1, 0), len(x) - 2)
        t = s - x[i]
        p = t ** np.arange(self.DEGREE + 1)
        j = self._j
        U = np.stack([p, np.r_[0.0, j[1:] * p[:-1]], np.r_[0.0, 0.0, j[2:] * (j[2:] - 1) * p[:-2]]])
        out = U @ self.C[i]
        return out[0], out[1], out[2]


class _Step:
    """The reference of one step in the model pinned at one contact."""

    def __init__(self, biped: Biped, gait, p: int, c: int, omega: float):
        cm = biped.contacts[c]
        self.c = c
        self.model = cm.model
        self.work = cm.new_data()
        n = biped.nq
        q, v, a = gait.q[p], gait.v[p], gait.a[p]
        c0 = gait.contacts[p]
        if c0 != c:  # a mirror-symmetric gait reused on the twin contact: map through the views
            src = biped.contacts[c0]
            x = src.to_view(q.T, v.T)
            q, v = (y.T for y in cm.from_view(x))
            a = (cm.view_affine(inverse=True)[0] @ src.view_P @ a.T).T
        mask = cm.actuated.copy()
        if gait.actuated[p][0] == 0:
            mask[0] = 0.0
        self.act = np.flatnonzero(mask > 0)
        self.lower = np.tril_indices(n, -1)
        self.T = float(gait.step_times[p])
        self.kp, self.kd = omega**2, 2.0 * omega
        self.timed = gait.phase == "time"
        if self.timed:
            s = gait.t[p] / self.T
            self.table = SmoothTable(s, q[:, self.act], v[:, self.act] * self.T, a[:, self.act] * self.T**2)
            return
        self.hip = cm.model.getFrameId(gait.hip_frame, pin.JOINT)
        self.points = PlanarPoints(cm.model, [self.hip], f"{biped.name} pinned at {cm.name}")
        X = np.array([self._hip(qi, vi, ai) for qi, vi, ai in zip(q, v, a)])  # x, ẋ, ẍ
        self.x0, self.dx = X[0, 0], X[-1, 0] - X[0, 0]
        if self.dx <= 0:
            raise PinbipedError("gait reference: the hip does not move forward over the step")
        s, sd, sdd = (X[:, 0] - self.x0) / self.dx, X[:, 1] / self.dx, X[:, 2] / self.dx
        if np.any(sd <= 0):
            raise PinbipedError("gait reference: the hip moves backward during the step (no phase variable)")
        D1 = v[:, self.act] / sd[:, None]
        D2 = (a[:, self.act] - D1 * sdd[:, None]) / (sd**2)[:, None]
        self.table = SmoothTable(s, q[:, self.act], D1, D2)

    def _hip(self, q, v, a):
        m, d = self.model, self.work
        pin.forwardKinematics(m, d, q, v, a)
        pin.updateFramePlacements(m, d)
        acc = pin.getFrameClassicalAcceleration(m, d, self.hip, pin.LOCAL_WORLD_ALIGNED).linear[0]
        vel = pin.getFrameVelocity(m, d, self.hip, pin.LOCAL_WORLD_ALIGNED).linear[0]
        return d.oMf[self.hip].translation[0], vel, acc

    def phase(self, t_step: float, q: np.ndarray, v: np.ndarray):
        """(s, ṡ, ∂s/∂q, s̈ at zero acceleration): the hip's x from the planar kinematics (a sum of
        link offsets turned by the joint pitches ψ = P q + c)."""
        if self.timed:
            return t_step / self.T, 1.0 / self.T, None, 0.0
        pts = self.points
        psi = pts.P @ q + pts.c
        cos, sin = np.cos(psi), np.sin(psi)
        A, B = pts.A[0], pts.B[0]
        rate = pts.P @ v
        dx = -A * sin + B * cos  # ∂x/∂ψ
        J = (dx @ pts.P) / self.dx
        drift = float((-A * cos - B * sin) @ (rate * rate)) / self.dx
        s = (float(A @ cos + B @ sin) - self.x0) / self.dx
        return s, float(J @ v), J, drift

    def torque(self, t_step: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        m, d = self.model, self.work
        s, sd, Js, drift = self.phase(t_step, q, v)
        h, h1, h2 = self.table(s)
        act = self.act
        y = q[act] - h
        yd = v[act] - h1 * sd
        w = -self.kp * y - self.kd * yd + h2 * sd * sd + h1 * drift
        Minv = pin.computeMinverse(m, d, q)
        Minv[self.lower] = Minv.T[self.lower]
        nle = pin.nonLinearEffects(m, d, q, v)
        MB = Minv[:, act]  # M⁻¹ Hᵀ
        Mn = Minv @ nle
        if Js is None:
            A, rhs = MB[act], w + Mn[act]
        else:
            A = MB[act] - np.outer(h1, Js @ MB)
            rhs = w + Mn[act] - h1 * (Js @ Mn)
        u = np.linalg.solve(A, rhs)
        tau = np.zeros(q.size)
        tau[act] = u
        return tau


class GaitTracker(Controller):
    """Walks a ``PoweredGait`` in closed loop (module docstring). ``omega``: the outputs' closed-loop
    bandwidth [rad/s] (default 8 sqrt(g/l)); ``zeta`` is fixed at 1 (critical damping)."""

    def __init__(self, biped: Biped, gait, omega: float | None = None):
        from .gait_opt import leg_length

        if biped.name != gait.robot or len(biped.contacts) != 2:
            raise PinbipedError(f"this gait is of {gait.robot}, not {biped.name}")
        if abs(biped.slope - gait.slope) > 1e-12:
            raise PinbipedError(
                f"this gait is for slope {gait.slope:g} rad; the biped is on {biped.slope:g} (Biped.from_urdf(..., slope={gait.slope!r}))"
            )
        self.biped, self.gait = biped, gait
        w0 = math.sqrt(biped.gravity / leg_length(biped))
        self.omega = 8.0 * w0 if omega is None else validate.number("omega [rad/s]", omega, 0.0, lo_open=True)
        self.steps = {}
        for c in range(len(biped.contacts)):
            p = gait.contacts.index(c) if c in gait.contacts else 0
            self.steps[c] = _Step(biped, gait, p, c, self.omega)
        self.failure: dict[int, str] = {}

    def torque(self, t, q, v, phase):
        tau = np.zeros_like(v)
        for j in range(q.shape[1]):
            st = self.steps[int(phase.contact[j])]
            try:
                tau[:, j] = st.torque(float(phase.t_step[j]), q[:, j], v[:, j])
            except np.linalg.LinAlgError:
                robot = int(phase.robot[j])
                self.failure.setdefault(robot, "gait tracker: the decoupling matrix is singular")
                tau[:, j] = np.nan
        return tau

    def explain(self, robot: int) -> str | None:
        return self.failure.get(robot)

    def initial_state(self, robot: int = 0) -> np.ndarray:
        return self.gait.x0.copy()

    def initial_contact(self, robot: int = 0) -> int:
        return self.gait.contact
