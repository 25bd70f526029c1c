"""Gait metrics from a recorded ``Trajectory``: period, length, speed, energies, work, power,
specific resistance, cost of transport, ZMP and contact forces.

Energies are exact (Pinocchio, per sample, in the world frame: the stance point's advance along the
slope counts in the potential). Actuator work and power are trapezoidal integrals over the recorded
samples; record densely (``SimOptions(max_step=...)``) where their accuracy matters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import trapezoid

from . import validate
from .errors import PinbipedError
from .robot import Biped
from .trajectory import Trajectory


@dataclass(frozen=True)
class StepMetrics:
    """One step, from just after a touchdown (or the start) to just after the next.

    period [s]; step_length: along the ground [m]; speed: horizontal speed [m/s];
    energy_start / energy_pre: total mechanical energy just after the step began / just before its
    touchdown [J]; kinetic_pre / kinetic_post: kinetic energy just before / after the touchdown [J];
    energy_lost: at the touchdown [J]; loss_coefficient: K+/K- (Asano-Luo ε) [-];
    restored_energy: E(T-) - E(0+) [J]; work_positive / work_negative / work_abs: actuator work
    [J]; gravity_work: potential energy released [J]; input_power: work_abs / period [W];
    specific_resistance: (work_abs + gravity_work) / (M g horizontal distance) [-];
    cost_of_transport: work_positive / (M g horizontal distance) [-];
    zmp_min / zmp_max: range of -u_ankle / R_z [m] (nan without an ankle actuator);
    normal_force_min: smallest vertical ground reaction [N]; friction_ratio_max: largest |R_x/R_z| [-].
    joint_strikes: joint strikes (knee strikes, joint stops) within the step; knee_strike_time: time
    into the step of the first [s] (nan: none); joint_strike_energy: energy they took [J].
    """

    period: float
    step_length: float
    speed: float
    energy_start: float
    energy_pre: float
    kinetic_pre: float
    kinetic_post: float
    energy_lost: float
    loss_coefficient: float
    restored_energy: float
    work_positive: float
    work_negative: float
    work_abs: float
    gravity_work: float
    input_power: float
    specific_resistance: float
    cost_of_transport: float
    zmp_min: float
    zmp_max: float
    normal_force_min: float
    friction_ratio_max: float
    joint_strikes: int = 0
    knee_strike_time: float = float("nan")
    joint_strike_energy: float = 0.0


@validate.checked(
    biped=validate.biped,
    contact=validate.contact_of,
    q=validate.joint_vector,
    v=validate.joint_vector,
    stance_x=validate.real(-1e9, 1e9),  # [m]: a walk of a million kilometres is a bad argument, not an overflow
)
def world_energy(biped: Biped, contact: int, q: np.ndarray, v: np.ndarray, stance_x: float) -> tuple[float, float]:
    """(kinetic, potential) [J] with the potential measured from the world origin of the walk
    (``stance_x``: the stance point's distance along the ground from it [m])."""
    return _world_energy(biped, contact, q, v, stance_x)


def _world_energy(biped: Biped, contact: int, q: np.ndarray, v: np.ndarray, stance_x: float) -> tuple[float, float]:
    cm = biped.contacts[contact]
    g = cm.model.gravity.linear
    pe = cm.potential_energy(q) - biped.mass * g[0] * stance_x
    return cm.kinetic_energy(q, v), pe


def zmp(tau: np.ndarray, reaction: np.ndarray) -> np.ndarray:
    """Centre of pressure along the ground from the stance contact [m] that the ankle torque
    ``tau[:, 0]`` [N m] needs under the ground reactions ``reaction`` (x, z) [N]: -u_ankle / R_z
    (the papers' flat foot; the foot must reach from its minimum to its maximum)."""
    return -np.asarray(tau)[:, 0] / np.asarray(reaction)[:, 1]


def has_ankle_motor(biped: Biped) -> bool:
    """Whether the stance ankle (the joint at the contact point) carries a torque: the one test of
    whether a ZMP and a foot length mean anything for this robot."""
    return bool(biped.spec.ankle_actuated)


@validate.checked(traj=validate.instance(Trajectory, "a pinbiped Trajectory (from simulate)"), steps=validate.whole(0))
def walked(traj: Trajectory, steps: int) -> bool:
    """The walk completed ``steps`` steps without a fall, an invalid impact or an error."""
    return traj.status == "ok" and traj.n_steps >= steps


@dataclass(frozen=True)
class ContactMetrics:
    """The stance contact over a run of samples.

    reaction: ground force on the robot per sample, world (x, z) [N]; zmp: -u_ankle / R_z per
    sample [m] (None without an ankle motor); zmp_min / zmp_max / foot_length_needed [m] (nan
    without an ankle motor); normal_force_min: smallest R_z [N]; friction_ratio_max: largest
    |R_x / R_z| [-].
    """

    reaction: np.ndarray
    zmp: np.ndarray | None
    zmp_min: float
    zmp_max: float
    foot_length_needed: float
    normal_force_min: float
    friction_ratio_max: float

    def summary(self) -> dict:
        """The scalar entries, JSON-ready (ZMP range as a pair, None without an ankle motor)."""
        ankle = self.zmp is not None
        return {
            "zmp_range": [self.zmp_min, self.zmp_max] if ankle else None,
            "foot_length_needed": self.foot_length_needed if ankle else None,
            "normal_force_min": self.normal_force_min,
            "friction_ratio_max": self.friction_ratio_max,
        }


def contact_metrics(biped: Biped, contact, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> ContactMetrics:
    """Ground reaction, ZMP and contact checks of samples (rows of q, v, tau) pinned at ``contact``
    (one index or name, or one per sample)."""
    validate.biped(biped)
    q, v, tau = (validate.rows(f"{name} ({biped.nq} joints)", a, biped.nq) for name, a in zip(("q", "v", "tau"), (q, v, tau)))
    if not q.shape == v.shape == tau.shape:
        raise PinbipedError(f"q, v and tau must have as many rows, got {len(q)}, {len(v)} and {len(tau)}")
    cs = validate.contacts(biped, contact, q.shape[0])
    R = np.array([biped.contacts[int(c)].ground_reaction(qi, vi, ti) for c, qi, vi, ti in zip(cs, q, v, tau)])
    z = zmp(tau, R) if has_ankle_motor(biped) else None
    zmin, zmax = (float(z.min()), float(z.max())) if z is not None else (float("nan"), float("nan"))
    return ContactMetrics(R, z, zmin, zmax, zmax - zmin, float(R[:, 1].min()), float(np.max(np.abs(R[:, 0] / R[:, 1]))))


@validate.checked(biped=validate.biped, traj=validate.trajectory)
def step_metrics(biped: Biped, traj: Trajectory) -> list[StepMetrics]:
    """Metrics of every completed step of a recorded trajectory."""
    if traj.n_steps == 0:
        raise PinbipedError("the trajectory has no completed step")
    mg = biped.mass * biped.gravity
    cos_slope = np.cos(traj.slope)
    out = []
    for k, ev in enumerate(traj.events):
        idx = np.flatnonzero(traj.step == k)
        if idx.size < 2:
            raise PinbipedError(f"step {k + 1} has fewer than two samples; simulate with record=True")
        t = traj.t[idx]
        c = int(traj.contact[idx[0]])
        K, P, power = [], [], []
        for i in idx:
            ke, pe = _world_energy(biped, c, traj.q[i], traj.v[i], traj.stance_x[i])
            K.append(ke)
            P.append(pe)
            power.append(traj.tau[i] * traj.v[i])
        K, P, power = np.array(K), np.array(P), np.array(power)
        cont = contact_metrics(biped, c, traj.q[idx], traj.v[idx], traj.tau[idx])
        w_pos = float(trapezoid(np.clip(power, 0, None).sum(axis=1), t))
        w_neg = float(trapezoid(np.clip(power, None, 0).sum(axis=1), t))
        w_abs = float(trapezoid(np.abs(power).sum(axis=1), t))
        after = np.flatnonzero(traj.step == k + 1)  # samples after the touchdown (none if the walk ends at it)
        if after.size:
            j = after[0]
            k_post, _ = _world_energy(biped, int(traj.contact[j]), traj.q[j], traj.v[j], traj.stance_x[j])
        else:
            k_post, _ = _world_energy(biped, ev.contact_post, ev.q_post, ev.v_post, ev.stance_x)
        period = float(t[-1] - (traj.t[idx[0]]))
        strikes = [e for e in traj.joint_events if e.kind == "strike" and e.step == k]
        dist = ev.step_length * cos_slope
        gravity_work = float(P[0] - P[-1])
        out.append(
            StepMetrics(
                period=period,
                step_length=ev.step_length,
                speed=dist / period,
                energy_start=float(K[0] + P[0]),
                energy_pre=float(K[-1] + P[-1]),
                kinetic_pre=float(K[-1]),
                kinetic_post=k_post,
                energy_lost=ev.energy_lost,
                loss_coefficient=k_post / K[-1] if K[-1] > 0 else float("nan"),
                restored_energy=float(K[-1] + P[-1] - K[0] - P[0]),
                work_positive=w_pos,
                work_negative=w_neg,
                work_abs=w_abs,
                gravity_work=gravity_work,
                input_power=w_abs / period,
                specific_resistance=(w_abs + gravity_work) / (mg * dist),
                cost_of_transport=w_pos / (mg * dist),
                zmp_min=cont.zmp_min,
                zmp_max=cont.zmp_max,
                normal_force_min=cont.normal_force_min,
                friction_ratio_max=cont.friction_ratio_max,
                joint_strikes=len(strikes),
                knee_strike_time=strikes[0].t - float(traj.t[idx[0]]) if strikes else float("nan"),
                joint_strike_energy=float(sum(e.energy_lost for e in strikes)),
            )
        )
    return out


def summary(steps: list[StepMetrics], mu: float | None = None) -> dict:
    """Averages (ranges for the ZMP and contact checks) over steps, as plain numbers. With a
    friction coefficient ``mu``, ``contact_violations`` lists the steps whose stance contact would
    lift (R_z <= 0) or slip (|R_x/R_z| > mu)."""
    if not steps:
        raise PinbipedError("no steps to summarise")
    if mu is not None:
        mu = validate.friction(mu)
    mean = {f: float(np.mean([getattr(s, f) for s in steps])) for f in StepMetrics.__dataclass_fields__}
    mean["zmp_min"] = float(min(s.zmp_min for s in steps))
    mean["zmp_max"] = float(max(s.zmp_max for s in steps))
    mean["foot_length_needed"] = mean["zmp_max"] - mean["zmp_min"]  # [m] (nan without an ankle actuator)
    mean["normal_force_min"] = float(min(s.normal_force_min for s in steps))
    mean["friction_ratio_max"] = float(max(s.friction_ratio_max for s in steps))
    bad = []
    for k, s in enumerate(steps):
        if s.normal_force_min <= 0:
            bad.append(f"step {k + 1}: normal force {s.normal_force_min:.3g} N <= 0 (the stance foot lifts)")
        elif mu is not None and s.friction_ratio_max > mu:
            bad.append(f"step {k + 1}: |R_x/R_z| = {s.friction_ratio_max:.3g} > mu = {mu} (the stance foot slips)")
    mean["contact_violations"] = bad
    return mean


def joint_limit_violations(biped: Biped, traj: Trajectory) -> list[dict]:
    """Joints that left their URDF limits during a walk (the walk is not stopped: hard stops are
    events of their own). One dict per joint: joint, lower/upper limit and worst excursion [rad] in
    the URDF's sign, first time t [s]. Unlimited joints (continuous, +-Inf) never appear."""
    out: dict[str, dict] = {}
    for c, cm in enumerate(biped.contacts):
        rows = np.flatnonzero(traj.contact == c)
        if rows.size == 0:
            continue
        m = cm.model
        for j in range(2, m.njoints):  # joint 1 is the ankle at the contact
            name, k = m.names[j], m.idx_qs[j]
            lim = biped.joint_limits.get(name)
            if lim is None:
                continue
            lo, hi = m.lowerPositionLimit[k], m.upperPositionLimit[k]
            q = traj.q[rows, k]
            over = np.maximum(q - hi, lo - q)
            bad = np.flatnonzero(over > 1e-9)
            if bad.size == 0:
                continue
            worst = float(over[bad].max())
            rec = out.setdefault(name, {"joint": name, "lower": lim[0], "upper": lim[1], "excess": 0.0, "t": float(traj.t[rows[bad[0]]])})
            rec["excess"] = max(rec["excess"], worst)
            rec["t"] = min(rec["t"], float(traj.t[rows[bad[0]]]))
    return sorted(out.values(), key=lambda r: r["t"])
