"""The black box the Satoh–Fujimoto learner experiments on: the PD-closed-loop robot Σ̄ (Eq. 13).

One experiment runs the robot pinned at its stance contact over [t0, t1] from an initial state in
the paper's coordinates (the robot's view: angles θ, rates θ̇) with a sampled feedforward input ū,
and returns what a laboratory would record: the output y = θ and its rate on the sample grid, the
swing contact's height (from the robot's frames), and the state just after the touchdown the robot
makes at t1 (its inelastic impact and relabelling, in the view of the new stance). The learner
sees nothing else of the model.

Input u is the generalised force conjugate to θ (Eq. 8: u = S v for the kneed biped); the joint
torques are τ = Pᵀ u for θ = P q + c, so u = -K_P θ - K_D θ̇ + ū becomes
τ = -Pᵀ K_P P q - Pᵀ K_D P v + Pᵀ (ū - K_P c). Integration is fixed-step RK4 on the sample grid
(ū linear between samples), in Pinocchio's coordinates with its ABA; a ``SimOptions`` with
``method = 'rk4'`` sets the largest step (``dt``), so each sample interval is split into
⌈(t1 / samples) / dt⌉ equal RK4 steps (never fewer than the stability rule below asks for).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pinbiped import Biped, PinbipedError, SimOptions, Status, core
from pinbiped.dynamics import symmetrize
from pinbiped.impact import impact

RK4_DECAY = 0.95  # |R(hλ)| of RK4 kept below this for every fast mode (|hλ| >= 1) of the PD loop
MAX_SUBSTEPS = 16
MODE_SAMPLES = 20  # the PD loop's modes are checked at about this many samples of a trial


@dataclass(frozen=True)
class Experiment:
    """What one trial records. t: sample times [s] (N+1,); y, dy: output θ [rad] and rate [rad/s]
    (N+1, n); ubar: the feedforward input [N m] (N+1, n); toe: swing-contact height [m] (N+1,);
    fall: fall-frame height [m] (N+1,) (inf without one); y_post, dy_post: the state just after the
    touchdown at t1 in the new stance's view [rad], [rad/s]; step: new contact relative to the old,
    (x, z) [m]; status: a ``Status``: OK, FELL (fall frame below the spec's height), NAN (the state
    blew up) or INVALID_IMPACT (the old stance would not lift off); liftoff: the old stance point's vertical
    velocity just after the touchdown [m/s] (a real touchdown has it >= 0)."""

    t: np.ndarray
    y: np.ndarray
    dy: np.ndarray
    ubar: np.ndarray
    toe: np.ndarray
    fall: np.ndarray
    y_post: np.ndarray
    dy_post: np.ndarray
    step: np.ndarray
    status: Status
    liftoff: float = math.nan


def _rk4_damps(z: np.ndarray) -> bool:
    """RK4's amplification |R(z)| = |1 + z + z²/2 + z³/6 + z⁴/24| <= RK4_DECAY for every z = hλ
    with |z| >= 1 (slower modes are resolved; on the real axis this allows |z| up to 2.75)."""
    z = z[np.abs(z) >= 1.0]
    return bool(np.all(np.abs(1 + z * (1 + z * (0.5 + z * (1 / 6 + z / 24)))) <= RK4_DECAY))


def plant_options(t1: float, samples: int) -> SimOptions:
    """The plant's default integration: RK4 with one step per sample (dt = t1 / samples [s])."""
    return SimOptions(method="rk4", dt=float(t1) / int(samples))


def substeps_for(options: SimOptions, t1: float, samples: int) -> int:
    """RK4 steps per sample interval for ``options``: the fewest equal steps no longer than ``dt``;
    a ``PinbipedError`` for what the plant cannot honour (an adaptive method, ``record = False``)."""
    if not isinstance(options, SimOptions):
        raise PinbipedError(f"options must be a SimOptions, got {type(options).__name__}")
    if options.method != "rk4":
        raise PinbipedError(
            f"the ILC plant integrates with fixed-step RK4 on its sample grid; method '{options.method}' is not"
            " supported (choose method 'rk4' and a dt)"
        )
    if not options.record:
        raise PinbipedError("the ILC plant records every sample (the learner's output y); record = False is not supported")
    hs = float(t1) / int(samples)
    sub = max(1, math.ceil(hs / options.dt * (1.0 - 1e-12)))  # dt = hs up to rounding: one step
    if sub > MAX_SUBSTEPS:
        raise PinbipedError(f"dt = {options.dt} s needs {sub} RK4 steps per sample of {hs:.4g} s; the plant allows at most {MAX_SUBSTEPS}")
    return sub


class PDPlant:
    """The closed loop Σ̄ of one biped: PD gains ``kp`` [N m/rad], ``kd`` [N m s/rad] on the view
    angles, horizon ``t1`` [s] from t0 = 0, ``samples`` samples, pinned at ``contact``. ``options``:
    the integration (``SimOptions``; default: one RK4 step per sample, ``plant_options``)."""

    def __init__(self, biped: Biped, kp, kd, t1: float, samples: int, contact: int = 0, options: SimOptions | None = None):
        cm = biped.contacts[contact]
        n = biped.nq
        if len(cm.others) != 1:
            raise PinbipedError(f"{biped.name}: the ILC learner needs a biped (two contacts), it has {len(biped.contacts)}")
        if not cm.actuated.all():
            free = [cm.model.names[j] for j in range(1, cm.model.njoints) if not cm.actuated[cm.model.idx_vs[j]]]
            raise PinbipedError(
                f"{biped.name}: the ILC learner needs every joint actuated (u conjugate to θ); unactuated: {free}"
                " (a point foot may declare ankle_actuated = true in the spec; on the command line: --ankle-torque)"
            )
        if cm.to_view(np.zeros(n), np.zeros(n)).size != 2 * n:
            raise PinbipedError(f"{biped.name}: the view has {cm.to_view(np.zeros(n), np.zeros(n)).size // 2} angles for {n} joints")
        if not (np.isfinite(t1) and t1 > 0):
            raise PinbipedError(f"t1 must be a positive time [s], got {t1}")
        if int(samples) < 4:
            raise PinbipedError(f"samples must be at least 4, got {samples}")
        kp = np.broadcast_to(np.asarray(kp, dtype=float), (n,)).copy()
        kd = np.broadcast_to(np.asarray(kd, dtype=float), (n,)).copy()
        if not (np.all(np.isfinite(kp)) and np.all(np.isfinite(kd)) and kp.min() > 0 and kd.min() > 0):
            raise PinbipedError(f"PD gains must be positive (Eq. 13), got kp={kp.tolist()}, kd={kd.tolist()}")
        self.biped, self.contact, self.n = biped, contact, n
        self.other = cm.others[0]
        self.kp, self.kd = kp, kd
        self.t1 = float(t1)
        self.samples = int(samples)
        self.t = np.linspace(0.0, self.t1, self.samples + 1)
        self.P, self.c = cm.view_affine()  # θ = P q + c, for the vectorised loops below
        self.Pinv, self._d = cm.view_affine(inverse=True)  # q = P⁻¹ θ + d
        self.Kq, self.Kv = cm.view_gain(kp), cm.view_gain(kd)
        self._K = np.hstack([self.Kq, self.Kv])
        self._kp_c = self.kp * self.c  # the input's offset: the feed-forward is Pᵀ(ū - K_P c)
        self.options = plant_options(self.t1, self.samples) if options is None else options
        self.sub = substeps_for(self.options, self.t1, self.samples)  # RK4 steps per sample of the last trial (see _substeps)
        # y+ = C y- + c_C: the leg exchange of Eq. 11 from the robot's relabel map
        self.C, self.C_offset = biped.view_relabel(contact, self.other)
        self._cm = cm
        self._model, self._data = cm.model, cm.new_data()  # the plant's own work data
        self._has_fall = biped.spec.guard.fall_frame is not None
        self._fall_height = biped.spec.guard.fall_height
        self._no_fall = np.full(self.samples + 1, np.inf)  # the fall heights of a robot without a fall frame (shared, read-only)
        self._no_fall.flags.writeable = False

    # ------------------------------------------------------------------ the experiment
    def run(self, x0, ubar) -> Experiment:
        """One trial from view state ``x0`` = (θ, θ̇) with input samples ``ubar`` (N+1, n)."""
        n, N = self.n, self.samples
        x0 = np.asarray(x0, dtype=float)
        ubar = np.asarray(ubar, dtype=float)
        if ubar.shape != (N + 1, n):
            raise PinbipedError(f"input must have shape {(N + 1, n)}, got {ubar.shape}")
        if x0.shape != (2 * n,) or not np.isfinite(x0).all():
            raise PinbipedError(f"initial state must be {2 * n} finite numbers (angles and rates), got {x0.tolist()}")
        return self._trials(x0[:, None], ubar[None], single=True)[0]

    def run_batch(self, x0, ubars) -> list[Experiment]:
        """Trials from the view state ``x0`` (2n,) or one per trial (B, 2n), with the inputs
        ``ubars`` (B, N+1, n), integrated together (compiled: threads across trials; Python: one
        ``pinocchio.abaInParallel`` call per RK4 stage); substeps as ``run`` chooses them, judged
        on the first trial."""
        n, N = self.n, self.samples
        ubars = np.asarray(ubars, dtype=float)
        if ubars.ndim != 3 or ubars.shape[1:] != (N + 1, n):
            raise PinbipedError(f"inputs must have shape (B, {N + 1}, {n}), got {ubars.shape}")
        x0 = np.asarray(x0, dtype=float)
        if x0.shape not in ((2 * n,), (len(ubars), 2 * n)) or not np.isfinite(x0).all():
            raise PinbipedError(f"initial states must be {2 * n} finite numbers or one row of them per trial, got shape {x0.shape}")
        return self._trials(np.broadcast_to(x0, (len(ubars), 2 * n)).T, ubars, single=False)

    def _trials(self, X0, ubars, single: bool) -> list[Experiment]:
        """The trials from view states X0 (2n, B) with inputs ``ubars`` (B, N+1, n): on the compiled
        core when it is there (``options.engine`` 'auto'; 'compiled' refuses to run without it;
        'python' runs the reference below), the whole trial in C++ (the PD loop, the substep
        check, the records)."""
        compiled = self.options.engine != "python" and core.available()
        if self.options.engine == "compiled" and not compiled:
            raise PinbipedError("SimOptions(engine='compiled'): the ILC plant's compiled trial needs pinbiped._core, not built here")
        if compiled:
            stride = max(1, self.samples // MODE_SAMPLES)
            sub, rows = core.plant_trials(
                self.biped,
                self.contact,
                X0,
                list(ubars),
                (self.Pinv, self._d),
                self._kp_c,
                self._K,
                self.t1,
                self.sub,
                MAX_SUBSTEPS,
                single,
                RK4_DECAY,
                stride,
            )
            self.sub = sub
            return [self._experiment(*row[:-1], ubar) for row, ubar in zip(rows, ubars)]
        q, v = self._cm.from_view(X0)
        tb = np.einsum("bkj,ji->kib", ubars - self._kp_c, self.P)  # Pᵀ(ū - K_P c): (N+1, nq, B)
        if single:
            Q, V = self._substeps(lambda sub: self._integrate(q[:, 0], v[:, 0], tb[:, :, 0], sub), lambda Q, V: (Q, V))
            return [self._record(Q, V, ubars[0])]
        Q, V = self._substeps(lambda sub: self._integrate(q, v, tb, sub), lambda Q, V: (Q[..., 0], V[..., 0]))
        return [self._record(Q[..., b], V[..., b], ubars[b]) for b in range(len(ubars))]

    def _substeps(self, integrate, first):
        """Integrate with ``sub`` RK4 steps per sample, from the last trial's ``sub``: doubled until
        RK4 damps every fast mode of the PD loop along the ``first`` trajectory (``RK4_DECAY``), and
        never lowered again, so that the trials a learner compares are integrated alike. ``sub``
        is part of a checkpoint (the plant's state). (The Python reference of ``pd_check`` in
        ``src/core/plant.cpp``.)"""
        N, sub = self.samples, self.sub
        while True:
            Q, V = integrate(sub)
            Qf, Vf = first(Q, V)
            if sub >= MAX_SUBSTEPS or (np.all(np.isfinite(Vf)) and _rk4_damps(self._modes(Qf) * self.t1 / (N * sub))):
                break
            sub = min(2 * sub, MAX_SUBSTEPS)
        self.sub = sub
        return Q, V

    def _integrate(self, q, v, tb, sub: int) -> tuple[np.ndarray, np.ndarray]:
        """RK4 with ``sub`` steps per sample, ū linear in between; states at the samples. ``q``, ``v``
        (nq,) for one trial or (nq, B) for a batch (then ``tb`` is (N+1, nq, B)). The Python
        reference of ``pd_rollout`` in ``src/core/plant.cpp``."""
        N = self.samples
        h = self.t1 / (N * sub)
        if sub == 1:
            T0, T1 = tb[:-1], tb[1:]
        else:  # the input on the fine grid
            fine = np.arange(N * sub + 1) / sub
            T = np.stack([np.interp(fine, np.arange(N + 1), col) for col in tb.reshape(N + 1, -1).T], axis=1).reshape((-1,) + tb.shape[1:])
            T0, T1 = T[:-1], T[1:]
        TM = 0.5 * (T0 + T1)
        n = self.n
        X = np.empty((N + 1, 2 * n) + q.shape[1:])
        x = np.concatenate((q, v))  # the state (q, v) stacked: one gain product per stage
        X[0] = x
        m, d, K = self._model, self._data, self._K
        single = q.ndim == 1
        if single:
            aba = lambda x, tau: pin.aba(m, d, x[:n], x[n:], tau)  # noqa: E731
        else:
            pool = self.biped.pools[self.biped.contacts[self.contact].dyn_class]
            aba = lambda x, tau: pin.abaInParallel(1, pool, x[:n], x[n:], tau).reshape(tau.shape)  # noqa: E731
        cat = np.concatenate
        h2, h6 = 0.5 * h, h / 6.0
        with np.errstate(all="ignore"):
            for i in range(N * sub):
                k1 = cat((x[n:], aba(x, T0[i] - K @ x)))
                x2 = x + h2 * k1
                k2 = cat((x2[n:], aba(x2, TM[i] - K @ x2)))
                x3 = x + h2 * k2
                k3 = cat((x3[n:], aba(x3, TM[i] - K @ x3)))
                x4 = x + h * k3
                k4 = cat((x4[n:], aba(x4, T1[i] - K @ x4)))
                x = x + h6 * (k1 + 2.0 * (k2 + k3) + k4)
                if (i + 1) % sub == 0:
                    k = (i + 1) // sub
                    X[k] = x
                    if single:
                        if not x @ x < 1e12:  # blown up (or NaN)
                            X[k:] = np.nan
                            break
                    elif not np.abs(x).max() < 1e6:
                        bad = ~(np.abs(x).max(axis=0) < 1e6)
                        x[:, bad] = np.nan
                        X[k:, :, bad] = np.nan
                        if bad.all():
                            break
        Q, V = X[:, :n], X[:, n:]
        return Q, V

    def _modes(self, Q: np.ndarray) -> np.ndarray:
        """Eigenvalues λ [1/s] of the PD loop with M frozen, (λ² M + λ K_D + K_P) x = 0, at about
        MODE_SAMPLES samples of a trial (gravity and Coriolis terms are slow beside them)."""
        n = self.n
        Mi = np.linalg.inv([symmetrize(pin.crba(self._model, self._data, q)) for q in Q[:: max(1, self.samples // MODE_SAMPLES)]])
        A = np.zeros((len(Mi), 2 * n, 2 * n))
        A[:, :n, n:] = np.eye(n)
        A[:, n:, :n] = -Mi @ self.Kq
        A[:, n:, n:] = -Mi @ self.Kv
        return np.linalg.eigvals(A).ravel()

    def _record(self, Q: np.ndarray, V: np.ndarray, ubar: np.ndarray) -> Experiment:
        """A Python-integrated trial's record (the reference of ``record_trial`` in ``src/core/plant.cpp``)."""
        y, dy = Q @ self.P.T + self.c, V @ self.P.T
        if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(V))):
            return self._experiment(y, dy, None, None, None, None, None, math.nan, False, ubar)
        res = impact(self.biped, self.contact, self.other, Q[-1], V[-1])
        x_post = self.biped.to_view(self.other, res.q_post, res.v_post)
        z = self._cm.point_heights(Q.T)
        fall = z[-1] if self._has_fall else None
        n = self.n
        return self._experiment(y, dy, z[0], fall, x_post[:n], x_post[n:], res.step_vector, res.liftoff_velocity, res.valid, ubar)

    def _experiment(self, y, dy, toe, fall, y_post, dy_post, step, liftoff: float, valid: bool, ubar) -> Experiment:
        """The ``Experiment`` of view samples (y, ẏ), the swing contact's and the fall frame's
        heights (fall None: the robot has no fall frame), the touchdown's post-impact view state,
        step and lift-off rate; toe None: the trial blew up."""
        if toe is None:
            bad, nan = np.full(self.samples + 1, np.nan), np.full(self.n, np.nan)
            return Experiment(self.t, y, dy, ubar, bad, bad, nan, nan, np.full(2, np.nan), Status.NAN)
        status = Status.OK
        if fall is None:
            fall = self._no_fall
        elif fall.min() < self._fall_height:
            status = Status.FELL
        if status == Status.OK and not valid:
            status = Status.INVALID_IMPACT
        return Experiment(self.t, y, dy, ubar, toe, fall, y_post, dy_post, step, status, liftoff)

    # ------------------------------------------------------------------ kinematics for the cost
    def toe_height_gradient(self, y: np.ndarray) -> np.ndarray:
        """∂h/∂y of the swing contact's height [m/rad] at each sample of y (N+1, n) -> (N+1, n):
        from the robot's frames (Eq. 17 is the kneed biped's closed form of the same)."""
        Q = (y - self.c) @ self.Pinv.T
        return self._cm.point_height_gradients(Q.T, view=True, rows=1)[0]

    def pinned(self, e: Experiment, every: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, τ) in pinned coordinates at every ``every``-th sample of a trial (τ: the joint
        torques [N m] the PD loop applied)."""
        y, dy, ubar = e.y[::every], e.dy[::every], e.ubar[::every]
        Q, V = (y - self.c) @ self.Pinv.T, dy @ self.Pinv.T
        return Q, V, (ubar - self._kp_c) @ self.P - Q @ self.Kq.T - V @ self.Kv.T

    def ground_force(self, e: Experiment, every: int = 1) -> np.ndarray:
        """The ground's force on the robot at the stance contact, world (x, z) [N], at every
        ``every``-th sample."""
        cm = self._cm
        return np.array([cm.ground_reaction(q, v, t) for q, v, t in zip(*self.pinned(e, every))])

    def toe_rate(self, y: np.ndarray, dy: np.ndarray) -> np.ndarray:
        """Swing-contact vertical velocity [m/s] at each sample of (y, ẏ) (N+1, n)."""
        return np.einsum("ki,ki->k", self.toe_height_gradient(y), dy)

    def toe_height(self, y: np.ndarray) -> np.ndarray:
        """Swing-contact height [m] at each sample of y (N+1, n)."""
        Q = (y - self.c) @ self.Pinv.T
        return self._cm.point_heights(Q.T)[0]

    def pre_impact_angles(self, y_post: np.ndarray) -> np.ndarray:
        """The angles y- whose leg exchange is y_post: C⁻¹ (y_post - c_C)."""
        return np.linalg.solve(self.C, np.asarray(y_post) - self.C_offset)

    # ------------------------------------------------------------------ the model's impact (reporting, tests)
    def impact_matrix(self, y_minus: np.ndarray) -> np.ndarray:
        """Π(y⁻) in view coordinates, ẏ⁺ = Π ẏ⁻ (Eq. 12), from the robot's impact model. The learner
        never calls it; it reports the RLS estimation error against it."""
        n = self.n
        q, _ = self.biped.from_view(self.contact, np.concatenate([y_minus, np.zeros(n)]))
        Pi = np.empty((n, n))
        for j in range(n):
            res = impact(self.biped, self.contact, self.other, q, self.Pinv @ np.eye(n)[j])
            Pi[:, j] = self.biped.to_view(self.other, res.q_post, res.v_post)[n:]
        return Pi

    def true_pre_impact_velocity(self, y_minus: np.ndarray, dy_post: np.ndarray) -> np.ndarray:
        """ẏ⁻ = g_Π: the pre-impact rates the model's impact maps to ``dy_post`` (Eq. 15)."""
        return np.linalg.solve(self.impact_matrix(y_minus), dy_post)

    def true_inverse_jacobian(self, y_post: np.ndarray, dy_post: np.ndarray, step: float = 1e-6) -> np.ndarray:
        """∂g_Π/∂(y⁺, ẏ⁺) at (y_post, dy_post) from the model (central differences in y⁺), (n, 2n)."""
        n = self.n

        def g(yp):
            return self.true_pre_impact_velocity(self.pre_impact_angles(yp), dy_post)

        J = np.empty((n, 2 * n))
        for j in range(n):
            d = np.zeros(n)
            d[j] = step
            J[:, j] = (g(y_post + d) - g(y_post - d)) / (2 * step)
        J[:, n:] = np.linalg.inv(self.impact_matrix(self.pre_impact_angles(y_post)))
        return J

    def trajectory(self, e: Experiment, steps: int = 1):
        """The trial as a ``Trajectory`` (viewer, plots, ``pinbiped metrics``), repeated ``steps`` times
        as a walk: each repetition starts where the previous touchdown put the new stance contact.
        tau holds the joint torques the PD loop applied at the samples (τ = Pᵀ u, u = ū - K_P θ -
        K_D θ̇ in the view angles, so the same u in the mirrored stance); each repetition ends in the
        robot's own impact at t1 (an ``Event``, pre- and post-impact states as the impact map gives
        them; the next repetition restarts from x0, which the learned gait's x⁺ matches to its
        periodicity error). The status is the trial's: 'ok', 'fell', 'invalid_impact' or 'nan'."""
        from pinbiped import Trajectory
        from pinbiped.trajectory import Event

        n, S = self.n, e.t.size
        u = e.ubar - self.kp * e.y - self.kd * e.dy  # the generalised force on the view angles
        rows_t, rows_q, rows_v, rows_tau, rows_c, rows_s, rows_x, events = [], [], [], [], [], [], [], []
        x_stance = 0.0
        for k in range(steps):
            c = self.contact if k % 2 == 0 else self.other
            c_new = self.other if c == self.contact else self.contact
            cm = self.biped.contacts[c]
            # the same motion in the mirrored stance: equal view angles, that contact's pinned coordinates
            Q, V = (a.T for a in cm.from_view(np.hstack([e.y, e.dy]).T))  # rows: samples
            rows_q.append(Q)
            rows_v.append(V)
            rows_tau.append(cm.joint_torque(u.T).T)
            rows_t.append(e.t + k * self.t1)
            rows_c.append(np.full(S, c))
            rows_s.append(np.full(S, k))
            rows_x.append(np.full(S, x_stance))
            if e.status == "nan":
                break
            res = impact(self.biped, c, c_new, Q[-1], V[-1])
            events.append(Event.of_impact(self.biped, e.t[-1] + k * self.t1, k, c, c_new, Q[-1], V[-1], res, x_stance))
            x_stance += float(res.step_vector[0])
            if e.status != "ok" or k == steps - 1:  # the state after the last touchdown closes the walk
                ev = events[-1]
                y_post, dy_post = ev.x_post[:n], ev.x_post[n:]
                rows_q.append(ev.q_post[None])
                rows_v.append(ev.v_post[None])
                rows_tau.append(self.biped.contacts[c_new].joint_torque(e.ubar[0] - self.kp * y_post - self.kd * dy_post)[None])
                rows_t.append(np.array([ev.t]))
                rows_c.append(np.array([c_new]))
                rows_s.append(np.array([k + 1]))
                rows_x.append(np.array([x_stance]))
                break
        return Trajectory(
            self.biped,
            self.biped.slope,
            np.concatenate(rows_t),
            np.concatenate(rows_q),
            np.concatenate(rows_v),
            np.concatenate(rows_tau),
            np.concatenate(rows_c),
            np.concatenate(rows_s),
            np.concatenate(rows_x),
            events=tuple(events),
            status=e.status,
            reason=f"ILC trial: {e.status}",
            meta={"method": "ilc", "t1": self.t1, "samples": self.samples, "ankle_actuated": bool(self.biped.spec.ankle_actuated)},
        )
