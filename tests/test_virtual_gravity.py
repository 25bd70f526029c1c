"""Virtual gravity (Asano & Luo's VPDW in its general form): the closed loop on level ground is the
passive robot on the virtual slope, so the passive limit cycle walks on level ground."""

import numpy as np
import pytest

from pinbiped import Biped, Phase, PinbipedError, simulate
from pinbiped.controllers.virtual_gravity import VirtualGravity
from pinbiped.poincare import find_fixed_point

PHI = 0.0525  # [rad]


def test_the_closed_loop_on_level_ground_is_the_passive_robot_on_the_virtual_slope(kneed):
    """For random states of both contacts: ABA on level ground with τ = g_0 - g_φ equals ABA on the
    slope φ with no torque (the kneed biped with torso: every joint driven, the ankle included)."""
    level, sloped = Biped.from_urdf("kneed_torso", slope=0.0), Biped.from_urdf("kneed_torso", slope=PHI)
    ctrl = VirtualGravity(level, PHI)
    rng = np.random.default_rng(5)
    for c in range(2):
        Q, V = rng.uniform(-0.6, 0.6, (level.nq, 4)), rng.uniform(-2, 2, (level.nq, 4))
        tau = ctrl.torque(np.zeros(4), Q, V, Phase(np.full(4, c), np.zeros(4, int), np.zeros(4), np.arange(4)))
        for j in range(4):
            a_level = level.contacts[c].acceleration(Q[:, j], V[:, j], tau[:, j])
            a_slope = sloped.contacts[c].acceleration(Q[:, j], V[:, j], np.zeros(level.nq))
            np.testing.assert_allclose(a_level, a_slope, atol=1e-10)


def test_the_compass_walks_its_passive_limit_cycle_on_level_ground(compass):
    level = Biped.from_urdf("compass", slope=0.0)
    fp = find_fixed_point(Biped.from_urdf("compass", slope=PHI))
    tr = simulate(level, VirtualGravity(level, PHI), fp.x, contact=fp.contact, steps=10)
    assert tr.status == "ok" and tr.n_steps == 10
    for e in tr.events[1::2]:  # every second step is back on the first contact
        np.testing.assert_allclose(e.x_post, fp.x, atol=1e-8)
    assert tr.events[0].t == pytest.approx(0.734460621336, abs=1e-8)  # Drake's CompassGait period at 0.0525 rad


def test_a_robot_with_an_unactuated_joint_is_refused_with_its_fix(tmp_path):
    from dataclasses import replace

    b = Biped.from_urdf("compass")
    point_foot = Biped.from_urdf("compass", spec=replace(b.spec, ankle_actuated=False))
    with pytest.raises(PinbipedError, match="ankle_actuated = true"):
        VirtualGravity(point_foot, PHI)
    with pytest.raises(PinbipedError, match="virtual slope"):
        VirtualGravity(b, float("nan"))
