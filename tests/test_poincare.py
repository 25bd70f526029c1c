import math

import numpy as np
import pytest
from conftest import COMPASS_FIXED_POINT

from pinbiped import Biped, PinbipedError
from pinbiped.cli import main
from pinbiped.metrics import step_metrics, world_energy
from pinbiped.poincare import FixedPointError, find_fixed_point, jacobian, return_map, return_map_batch


def test_rimless_wheel_fixed_point_and_multiplier(wheel):
    """Asano-Luo Eq. 9 in post-impact rate, and the multiplier ε = cos²(2π/N)."""
    N, M, l, g, phi = 8, 1.0, 1.0, wheel.gravity, wheel.slope
    alpha = 2 * math.pi / N
    eps = math.cos(alpha) ** 2
    K_minus = 2 * M * g * l * math.sin(alpha / 2) * math.sin(phi) / (1 - eps)
    fp = find_fixed_point(wheel)
    assert abs(fp.x[0] + alpha / 2) < 1e-9
    assert abs(fp.x[1] - math.sqrt(2 * eps * K_minus / (M * l**2))) < 1e-9
    lam = np.sort(np.abs(fp.multipliers))
    assert abs(lam[-1] - eps) < 1e-6 and lam[0] < 1e-6 and fp.stable


def test_passive_compass_fixed_point_energetics(compass):
    fp = find_fixed_point(compass)
    assert fp.residual <= 1e-10 and fp.stable
    assert np.all(np.abs(fp.multipliers) < 1)
    np.testing.assert_allclose(fp.x, COMPASS_FIXED_POINT, atol=1e-9)
    (s,) = step_metrics(compass, fp.trajectory)
    assert abs(s.specific_resistance - math.tan(compass.slope)) < 1e-6
    assert abs(s.energy_lost - s.gravity_work) < 1e-8  # energy balance of a passive gait
    assert abs(s.restored_energy) < 1e-9 and s.work_abs == 0.0  # gravity is inside E: E is conserved
    assert abs(s.loss_coefficient - s.kinetic_post / s.kinetic_pre) < 1e-15


def test_richardson_refined_jacobian_agrees(compass):
    J, _ = jacobian(compass, None, COMPASS_FIXED_POINT, eps=1e-5)
    Jr, _ = jacobian(compass, None, COMPASS_FIXED_POINT, eps=1e-5, richardson=True)
    assert np.abs(J - Jr).max() < 1e-6


def test_batched_and_single_return_maps_agree(compass):
    rng = np.random.default_rng(30)
    X = np.array(COMPASS_FIXED_POINT) + rng.normal(0, 0.01, (6, 4))
    Y, _ = return_map_batch(compass, None, X)
    for x, y in zip(X, Y):
        np.testing.assert_allclose(return_map(compass, None, x), y, atol=1e-12)


def test_energy_is_continuous_across_world_frames(compass):
    """World potential energy uses the stance point's advance: unchanged by the relabelling."""
    fp = find_fixed_point(compass)
    tr = fp.trajectory
    pre, post = np.flatnonzero(tr.step == 0)[-1], np.flatnonzero(tr.step == 1)[0]
    _, p_pre = world_energy(compass, int(tr.contact[pre]), tr.q[pre], tr.v[pre], tr.stance_x[pre])
    _, p_post = world_energy(compass, int(tr.contact[post]), tr.q[post], tr.v[post], tr.stance_x[post])
    assert abs(p_pre - p_post) < 1e-10


def test_asymmetric_biped_needs_and_finds_a_two_step_cycle(tmp_path):
    from importlib import resources

    folder = resources.files("pinbiped.urdf")
    urdf = (folder / "compass.urdf").read_text()
    head, tail = urdf.split('<link name="right_leg">')
    tail = tail.replace('<mass value="5.0"/>', '<mass value="5.1"/>', 1)
    (tmp_path / "lopsided.urdf").write_text(head + '<link name="right_leg">' + tail)
    (tmp_path / "lopsided.toml").write_text((folder / "compass.toml").read_text())
    b = Biped.from_urdf(tmp_path / "lopsided.urdf")
    assert len(b.pools) == 2
    with pytest.raises(PinbipedError, match="even cycle"):
        find_fixed_point(b)
    fp = find_fixed_point(b, cycle=2)
    assert fp.residual < 1e-10 and fp.stable
    steps = fp.trajectory.steps_summary()
    assert abs(steps[0]["period"] - steps[1]["period"]) > 1e-4  # the two steps differ


def test_fixed_point_failure_is_reported(compass):
    with pytest.raises(FixedPointError, match="did not complete"):
        find_fixed_point(compass, x0=[-0.27, 0.27, 0.3, 0.0])


def test_analyze_cli_json(capsys):
    import json

    assert main(["analyze", "compass", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in (
        "fixed_point",
        "period",
        "step_length",
        "speed",
        "multipliers",
        "stable",
        "specific_resistance",
        "energy_lost_per_step",
        "zmp_range",
        "newton_iterations",
        "residual",
    ):
        assert key in doc
    assert doc["stable"] and abs(doc["specific_resistance"] - math.tan(0.0525)) < 1e-6
    assert main(["analyze", "compass", "--x0", "-0.27,0.27,0.3,0"]) == 2
    assert "did not complete" in capsys.readouterr().err


def test_contact_checks_flag_slipping(compass):
    fp = find_fixed_point(compass)
    steps = step_metrics(compass, fp.trajectory)
    ratio = steps[0].friction_ratio_max
    assert 0 < ratio < 1 and steps[0].normal_force_min > 0
    from pinbiped.metrics import summary

    assert summary(steps, mu=ratio * 1.01)["contact_violations"] == []
    (msg,) = summary(steps, mu=ratio * 0.99)["contact_violations"]
    assert "slips" in msg
