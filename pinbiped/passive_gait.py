"""A robot's passive gait: the limit cycle it walks down a slope with no motor, found from its spec.

``search`` scans slopes from gentle to steep (``SLOPES``); on each it walks a batch of guesses a few
steps (straight legs split just after a touchdown, the stance leg turning forward, the swing leg
with it, slower, still or back; for knees, a knee bent) and runs Newton on the return map from the
first walkers (``gait_search.search_gait``), until it finds a stable gait that walks forward within
the URDF's joint limits. A robot whose legs have knee stops (``knee_joints``) is searched with its
knees lockable first (a knee reaching its straight stop strikes and locks while its leg stands),
then free. When nothing is found it says why: no guess walks, the gaits found are unstable or leave
the joint limits, or every touchdown stops the robot (a rimless wheel with spokes 90° apart).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from .errors import PinbipedError
from .poincare import FixedPoint

SLOPES = (0.05, 0.03, 0.07, 0.02, 0.09, 0.04, 0.06, 0.08, 0.1, 0.01)  # [rad] the order they are tried in


@dataclass(frozen=True)
class PassiveGait:
    """A stable passive gait. slope [rad]; fixed_point: the post-impact state and its multipliers;
    lockable: knee -> stop [rad] the gait locks (empty: none); period [s]; step_length [m]."""

    slope: float
    fixed_point: FixedPoint
    lockable: dict[str, float]
    period: float
    step_length: float


@dataclass(frozen=True)
class Search:
    """What ``search`` found: the gait, or None and why (one line)."""

    gait: PassiveGait | None
    why: str = ""


def knee_joints(urdf_path, spec: dict) -> dict[str, float]:
    """Knees for a spec's ``lockable`` table: the legs' joints (not locked by [reduction]) with a stop
    at their straight pose, in any style (a revolute limit near 0, a one-sided limit, or a
    ``continuous`` joint whose mirror twin has such a stop: it gets the twin's), one on each leg.
    {} if there are none or they do not pair up with the contacts."""
    from .plane import straight_stop
    from .robot import Biped
    from .sides import mirror_of
    from .spec import parse_spec
    from .urdf_read import read_urdf

    robot = read_urdf(str(urdf_path)).urdf.robot
    joints = {j.name: j for j in robot.joints if j.type != "fixed" and j.name not in spec.get("reduction", {})}
    knees = {n: s for n, j in joints.items() if (s := straight_stop(j)) is not None}
    for n in list(knees):
        twin = mirror_of(n, set(joints))
        if twin is not None and twin not in knees:
            knees[twin] = knees[n]
    if not knees:
        return {}
    try:
        locks = Biped.from_urdf(urdf_path, spec=parse_spec({**spec, "lockable": knees}, "starter spec")).locks
    except PinbipedError:
        return {}
    ok = all(bin(locks.standing(c)).count("1") == 1 for c in range(len(spec["contacts"])))
    return knees if ok else {}


def _base(biped, contact: int) -> np.ndarray:
    """View angles of the posture as drawn (the zero pose), legs' angles put at 0 (upright)."""
    cm = biped.contacts[contact]
    n = biped.nq
    theta = cm.to_view(np.zeros(n), np.zeros(n))[:n] if cm.view_P.shape[0] == n else np.zeros(n)
    for i, name in enumerate(biped.spec.view_names):
        if name.startswith(("theta_stance", "theta_swing")) or name == "theta":
            theta[i] = 0.0
    return theta


def guesses(biped, contact: int) -> np.ndarray:
    """Start states (B, 2n) around a touchdown: legs split by a few tenths of a radian, the stance leg
    turning forward, the swing leg with it, slower, still or back, knees straight or bent."""
    names = list(biped.spec.view_names)
    n = len(names)
    base = _base(biped, contact)
    if names == ["theta"]:  # a wheel: half a spoke angle behind, rolling forward
        half = math.pi / len(biped.contacts)
        return np.array([[-half, w] for w in (1.0, 0.6, 1.5, 2.0, 0.3)])
    n_swing = sum(name.startswith("theta_swing") for name in names)
    X = []
    for alpha, omega, k, bend in itertools.product(
        (0.2, 0.15, 0.25, 0.3, 0.1), (1.0, 1.25, 0.8, 1.6, 0.6), (1.0, 0.5, 0.2, 0.0, -1.0), (0.0, -0.3)
    ):
        if bend and n_swing < 2:
            continue
        x = np.zeros(2 * n)
        x[:n] = base
        for i, name in enumerate(names):
            if name.startswith("theta_stance"):
                x[i], x[n + i] = -alpha, omega
            elif name.startswith("theta_swing"):
                x[i], x[n + i] = alpha, k * omega
                if bend and name != f"theta_swing_{n_swing - 1}":  # below the swing hip: the knee bent
                    x[i] += bend
            else:
                x[n + i] = omega
        X.append(x)
    return _at_stops(biped, contact, np.array(X))


def _at_stops(biped, contact: int, X: np.ndarray) -> np.ndarray:
    """The guesses with the stance leg's lockable joints put at their stops, at rest (they start locked)."""
    locks = biped.locks
    if locks is None or not locks.standing(contact):
        return X
    cm = biped.contacts[contact]
    idx = locks.joint_indices(contact, locks.standing(contact))
    Q, V = cm.from_view(X.T)
    for i in idx:
        k = next(k for k in range(len(locks.names)) if locks.q_index[contact][k] == i)
        Q[i], V[i] = locks.stop_pinned(contact, k), 0.0
    return cm.to_view(Q, V).T


def _biped(urdf_path, spec: dict, lockable: dict[str, float], slope: float):
    from .robot import Biped
    from .spec import parse_spec

    data = {**spec, "initial": {**spec["initial"], "slope": slope}}
    if lockable:
        data["lockable"] = lockable
    else:
        data.pop("lockable", None)
    return Biped.from_urdf(urdf_path, spec=parse_spec(data, "spec"), slope=slope)


def distinct_contacts(biped) -> int:
    """How many of the robot's contacts are distinct points in its zero pose (x-z, apart by more
    than 1e-4 of their spread: angles written to 4 decimals put "one" point 1e-5 apart)."""
    cm = biped.contacts[0]
    x, z = cm.points.positions(np.zeros((biped.nq, 1)))
    pts = [(0.0, 0.0)] + [(float(x[k, 0]), float(z[k, 0])) for k in range(len(cm.others))]
    tol = 1e-4 * max(math.hypot(a, b) for a, b in pts)
    distinct: list[tuple[float, float]] = []
    for p in pts:
        if all(math.hypot(p[0] - a, p[1] - b) > tol for a, b in distinct):
            distinct.append(p)
    return len(distinct)


def takes_a_step(biped, X: np.ndarray) -> bool:
    """Whether any guess completes one passive step (a cheap test before the slope scan)."""
    from .simulate import simulate_batch

    c0 = biped.contact_index(biped.spec.initial_contact or biped.spec.contacts[0])
    with np.errstate(all="ignore"):
        runs = simulate_batch(biped, None, X, contacts=c0, steps=1, t_max=3.0)
    return any(tr.n_steps >= 1 for tr in runs)


def stops_at_impact(biped, X: np.ndarray, contact: int) -> bool:
    """Whether the touchdown from every guess that reaches one leaves the robot at rest (its rates
    below 0.1 % of theirs before)."""
    from .simulate import simulate_batch

    with np.errstate(all="ignore"):
        runs = simulate_batch(biped, None, X, contacts=contact, steps=1, t_max=5.0)
    done = [tr.events[0] for tr in runs if tr.events]
    n = biped.nq
    return bool(done) and all(np.abs(ev.x_post[n:]).max() <= 1e-3 * np.abs(ev.x_pre[n:]).max() for ev in done)


def search(urdf_path, spec: dict, knees: dict[str, float] | None = None, slopes=SLOPES, progress=None) -> Search:
    """The robot's stable passive gait on the first of ``slopes`` that has one (see the module text).
    ``spec``: the spec as a dict (what ``init`` writes); ``knees``: lockable candidates
    (``knee_joints``). ``progress``: a tqdm-like object updated per slope tried."""
    from .gait_search import search_gait
    from .metrics import joint_limit_violations

    why = []
    for lockable in [knees, {}] if knees else [{}]:
        steep = _biped(urdf_path, spec, lockable, max(slopes))
        if not takes_a_step(steep, guesses(steep, steep.contact_index(spec["initial"]["contact"]))):
            why.append(f"slope {max(slopes):g}: no guess takes a passive step" + (" with the knees locked" if lockable else ""))
            continue  # a torso that falls, a robot that folds: no slope will do
        for slope in slopes:
            biped = _biped(urdf_path, spec, lockable, slope)
            c0 = biped.contact_index(spec["initial"]["contact"])
            X = guesses(biped, c0)
            if progress is not None:
                progress.update(1)
            if biped.spec.view_names == ("theta",) and stops_at_impact(biped, X, c0):
                angle = 360.0 / distinct_contacts(biped)
                return Search(None, f"spokes {angle:g}° apart: the wheel stops at every impact (its touchdown leaves it at rest)")
            try:
                fp = search_gait(biped, None, X, c0, steps=4, tries=3)
            except PinbipedError as exc:  # FixedPointError, or a Newton iterate whose perturbed robots fall
                why.append(f"slope {slope:g}: {exc}")
                continue
            tr = fp.trajectory
            length = tr.events[0].step_length if tr.events else 0.0
            if length <= 0:
                why.append(f"slope {slope:g}: the gait found walks backwards")
                continue
            if joint_limit_violations(biped, tr):
                why.append(f"slope {slope:g}: the gait found leaves the URDF's joint limits")
                continue
            period = tr.events[0].t if tr.events else math.nan
            return Search(PassiveGait(slope, fp, dict(lockable), float(period), float(length)))
    first = why[0] if why else "nothing tried"
    return Search(None, f"none on slopes {min(slopes):g}..{max(slopes):g} rad ({first})")


def standing(urdf_path, spec: dict) -> list[float] | None:
    """A posture at rest for a spec with no passive gait: upright as drawn, the stance leg straight
    up, the swing foot lifted by its knee (thigh forward, shank back 0.3 rad) or, with no knee, the
    legs split 0.15 rad each way; None if the spec does not load."""
    try:
        biped = _biped(urdf_path, spec, {}, spec["initial"]["slope"])
    except PinbipedError:
        return None
    c0 = biped.contact_index(spec["initial"]["contact"])
    theta = _base(biped, c0)
    names = list(biped.spec.view_names)
    swing = [i for i, name in enumerate(names) if name.startswith("theta_swing")]
    if len(swing) >= 2:  # swing_0 is the lowest segment, the last the thigh
        theta[swing[-1]], theta[swing[-2]] = -0.3, 0.3
    else:
        for i, name in enumerate(names):
            theta[i] = -0.15 if name.startswith("theta_stance") else 0.15 if name.startswith("theta_swing") else theta[i]
    x = _at_stops(biped, c0, np.concatenate([theta, np.zeros(biped.nq)])[None, :])[0]
    return [round(float(v), 12) for v in x]
