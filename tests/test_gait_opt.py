"""Powered gaits by trajectory optimisation (controllers/gait_opt.py), walked in closed loop by
controllers/gait_track.py on the hybrid simulator, and re-checked there with pinbiped.metrics.

Three robots: kneed_torso with an ankle torque on a sole (fully actuated, timed reference), the same
robot without the ankle motor (RABBIT-like, underactuated: the hip indexes the reference) and Bolt
(point feet, hips and knees; its pinned models differ slightly, so the gait has two steps)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pinbiped import Biped, PinbipedError, SimOptions, simulate
from pinbiped.controllers.gait_opt import PoweredGait, find_powered_gait, leg_length
from pinbiped.controllers.gait_track import GaitTracker
from pinbiped.metrics import step_metrics, summary
from pinbiped.poincare import find_fixed_point
from pinbiped.spec import RobotSpec

SOLE = (-0.05, 0.15)  # heel, toe [m] along x of the kneed biped's contact
SECTION = SimOptions(rtol=1e-10, atol=1e-10, record=False)  # the return map, a little looser than the default (test time)


class Counter:
    """A tqdm-like progress object."""

    def __init__(self):
        self.n = 0
        self.postfix = {}

    def update(self, k=1):
        self.n += k

    def set_postfix(self, refresh=True, **kw):
        self.postfix = kw


def kneed_with_sole() -> tuple[Biped, dict]:
    """kneed_torso with a sole: in its spec when RobotSpec has a ``soles`` field, else the keyword."""
    b = Biped.from_urdf("kneed_torso")
    if "soles" in {f.name for f in dataclasses.fields(RobotSpec)}:
        spec = dataclasses.replace(b.spec, soles={c: SOLE for c in b.spec.contacts})
        return Biped.from_urdf("kneed_torso", spec=spec), {}
    return b, {"sole": SOLE}


@pytest.fixture(scope="module")
def kneed(tmp_path_factory):
    """The kneed biped's gait, found in two calls through a checkpoint: the first stops after 8
    iterations (and says why), the second resumes from the file."""
    b, kw = kneed_with_sole()
    ck = tmp_path_factory.mktemp("gait") / "kneed.npz"
    with pytest.raises(PinbipedError, match="no powered gait for kneed_torso: infeasible: .* after 8 iterations"):
        find_powered_gait(b, checkpoint=ck, max_iter=8, **kw)
    assert ck.exists()
    bar = Counter()
    gait = find_powered_gait(b, checkpoint=ck, progress=bar, **kw)
    assert gait.iterations > 8 and gait.solver == "converged"
    assert 0 < bar.n < gait.iterations  # one update per iteration of this call, which went on from the file
    return b, gait


@pytest.fixture(scope="module")
def rabbit():
    spec = dataclasses.replace(Biped.from_urdf("kneed_torso").spec, ankle_actuated=False)
    b = Biped.from_urdf("kneed_torso", spec=spec)
    return b, find_powered_gait(b)


@pytest.fixture(scope="module")
def bolt():
    b = Biped.from_urdf("bolt")
    return b, find_powered_gait(b)


def swing_heights(b: Biped, tr, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(fraction of step k's time, swing contact height [m]) at the recorded samples of step k."""
    idx = np.flatnonzero(tr.step == k)
    c = int(tr.contact[idx[0]])
    t = tr.t[idx]
    frac = (t - t[0]) / (t[-1] - t[0])
    return frac, b.contacts[c].point_heights(tr.q[idx].T)[0]


def check_plan(b: Biped, gait: PoweredGait, mu: float = 1.0):
    """The optimised gait's own numbers against its constraints."""
    l = leg_length(b)
    assert isinstance(gait, PoweredGait)
    assert gait.step_length >= 0.3 * l - 1e-6
    assert np.all(gait.step_lengths >= 0.3 * l - 1e-6)
    assert gait.friction_ratio_max <= mu + 1e-9
    assert gait.normal_force_min > 0
    assert gait.liftoff_velocity > 0 and gait.touchdown_velocity < 0
    assert np.all(gait.impulse[:, 1] > 0)
    assert np.all(gait.peak_torque[1:] <= gait.effort_limit[1:] + 1e-9)
    # the clearance profile clearance·sin²(π t/T): above it at 10 % of the step, near it at mid-step
    assert gait.clearance == pytest.approx(0.05 * l)
    assert gait.min_swing_height >= 0.9 * gait.clearance * math.sin(0.1 * math.pi) ** 2
    assert 0 < gait.period < 5 and gait.cost > 0 and gait.seconds > 0
    np.testing.assert_allclose(gait.t[:, -1], gait.step_times)


def check_walk(b: Biped, gait: PoweredGait, mu: float = 1.0):
    """20 steps in closed loop, and the metrics of the walked gait against the constraints."""
    ctrl = gait.controller(b)
    assert isinstance(ctrl, GaitTracker)
    tr = simulate(b, ctrl, gait.x0, contact=gait.contact, steps=20)
    assert tr.status == "ok" and tr.n_steps == 20, tr.reason
    steps = step_metrics(b, tr)
    su = summary(steps, mu=mu)
    assert su["contact_violations"] == []
    assert su["friction_ratio_max"] <= mu
    assert su["normal_force_min"] > 0
    assert su["step_length"] >= 0.3 * leg_length(b) - 1e-6
    for s in steps:
        assert s.step_length >= 0.3 * leg_length(b) - 1e-6
    for k in range(20):
        frac, h = swing_heights(b, tr, k)
        inner = (frac >= 0.1) & (frac <= 0.9)
        profile = gait.clearance * np.sin(np.pi * frac[inner]) ** 2
        assert np.all(h[inner] >= 0.9 * profile - 1e-4), k
        assert h[(frac >= 0.45) & (frac <= 0.55)].min() >= 0.9 * gait.clearance
    # the walk repeats the plan: period and step as planned
    assert su["period"] == pytest.approx(gait.period / gait.cycle, rel=2e-3)
    return tr, su


def check_fixed_point(b: Biped, gait: PoweredGait):
    fp = find_fixed_point(b, gait.controller(b), gait.x0, contact=gait.contact, cycle=gait.cycle, options=SECTION, eps=3e-4, tol=1e-8)
    mult = np.abs(fp.multipliers)
    assert fp.stable and mult.max() < 1.0, mult
    assert np.abs(fp.x - gait.x0).max() < 1e-3  # the closed-loop cycle is the plan's, to the discretisation
    return mult


# ---------------------------------------------------------------------------------------------- kneed biped, ankle torque on a sole
def test_kneed_sole_gait_meets_its_constraints(kneed):
    b, gait = kneed
    check_plan(b, gait)
    assert gait.cycle == 1 and gait.phase == "time" and not gait.underactuated
    assert gait.sole == SOLE
    lo, hi = gait.zmp_range[0]
    assert SOLE[0] <= lo <= hi <= SOLE[1]
    assert gait.effort_limit[0] == pytest.approx(max(-SOLE[0], SOLE[1]) * gait.normal_force_min)
    np.testing.assert_array_equal(gait.effort_limit[1:], 100.0)  # the URDF's effort limits


def test_kneed_sole_walks_20_steps_inside_its_constraints(kneed):
    b, gait = kneed
    _, su = check_walk(b, gait)
    assert SOLE[0] <= su["zmp_min"] <= su["zmp_max"] <= SOLE[1]  # ZMP inside the sole in closed loop


def test_kneed_sole_closed_loop_cycle_is_stable(kneed):
    b, gait = kneed
    assert check_fixed_point(b, gait).max() < 1e-3  # timed computed torque: perturbations die within a step


# ---------------------------------------------------------------------------------------------- RABBIT-like: no ankle motor
def test_rabbit_gait_has_no_ankle_torque(rabbit):
    b, gait = rabbit
    check_plan(b, gait)
    assert gait.underactuated and gait.phase == "hip" and gait.zmp_range is None and gait.sole is None
    assert np.all(gait.actuated[:, 0] == 0)
    np.testing.assert_array_equal(gait.tau[..., 0], 0.0)
    assert gait.peak_torque[0] == 0.0


def test_rabbit_walks_20_steps_with_zero_ankle_torque(rabbit):
    b, gait = rabbit
    tr, _ = check_walk(b, gait)
    np.testing.assert_array_equal(tr.tau[:, 0], 0.0)


def test_rabbit_closed_loop_cycle_is_stable(rabbit):
    b, gait = rabbit
    mult = check_fixed_point(b, gait)
    assert 0.1 < mult.max() < 1.0  # the zero dynamics' multiplier (the outputs' ones are ~0)


# ---------------------------------------------------------------------------------------------- Bolt: point feet, period two
def test_bolt_gait_is_period_two_without_ankle_torque(bolt):
    b, gait = bolt
    assert len(b.pools) == 2 and gait.cycle == 2 and gait.contacts == (0, 1)
    check_plan(b, gait)
    assert gait.underactuated and gait.zmp_range is None
    np.testing.assert_array_equal(gait.tau[..., 0], 0.0)


def test_bolt_walks_20_steps(bolt):
    b, gait = bolt
    tr, _ = check_walk(b, gait)
    np.testing.assert_array_equal(tr.tau[:, 0], 0.0)


def test_bolt_closed_loop_cycle_is_stable(bolt):
    b, gait = bolt
    check_fixed_point(b, gait)


# ---------------------------------------------------------------------------------------------- impossible requests
def one_line(exc) -> str:
    text = str(exc.value)
    assert "\n" not in text and text
    return text


def test_a_step_longer_than_the_legs_is_refused():
    b = Biped.from_urdf("kneed_torso")
    with pytest.raises(PinbipedError, match="infeasible: step_length 3 m is beyond the legs' reach") as exc:
        find_powered_gait(b, step_length=3.0)
    one_line(exc)


def test_too_little_friction_for_the_slope_is_refused():
    b = Biped.from_urdf("kneed_torso")
    with pytest.raises(PinbipedError, match=r"infeasible: friction mu = 0.2 .* slope of 0.3 rad") as exc:
        find_powered_gait(b, slope=0.3, mu=0.2)
    one_line(exc)


def test_a_search_that_stops_says_which_constraint_fails():
    b = Biped.from_urdf("bolt")
    with pytest.raises(PinbipedError, match=r"no powered gait for bolt: infeasible: .+ \(violated by .+ after 2 iterations") as exc:
        find_powered_gait(b, max_iter=2)
    one_line(exc)


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"mu": 0.0}, "mu"),
        ({"step_length": -0.1}, "step_length"),
        ({"knots": 2}, "knots"),
        ({"speed": 50.0}, "speed"),
        ({"sole": (0.1, 0.2)}, "heel < 0 < toe"),
    ],
)
def test_bad_arguments_are_one_line_errors(kw, needle):
    b = Biped.from_urdf("kneed_torso")
    with pytest.raises(PinbipedError, match=needle) as exc:
        find_powered_gait(b, **kw)
    one_line(exc)
