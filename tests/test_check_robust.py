"""`pinbiped check` on every bundled robot, and URDF joint axes that are not directions (found by
tests/test_cli_fuzz.py: an `inf` in an <axis> crashed the reader with an AttributeError)."""

import pytest

from pinbiped import Biped, PinbipedError
from pinbiped.cli import main
from pinbiped.parametric import write_robot
from pinbiped.robot import bundled_robots


@pytest.mark.parametrize("name", bundled_robots())
def test_every_bundled_robot_passes_check(name, capsys):
    """kneed_torso's [view] segments end at knee joints' frames, which the loader accepts; check
    reported them as 'not a link' (exit 2 on a bundled robot)."""
    assert main(["check", name]) == 0, capsys.readouterr()


AXES = [("0.0 inf 0.0", "non-finite entry [0.0, inf, 0.0]"), ("nan 1 0", "non-finite"), ("0 0 0", "no length")]


@pytest.mark.parametrize("axis, words", AXES)
def test_joint_axis_that_is_not_a_direction(tmp_path, capsys, axis, words):
    urdf, _ = write_robot("compass", tmp_path / "c.urdf")
    urdf.write_text(urdf.read_text().replace('<axis xyz="0.0 1.0 0.0"/>', f'<axis xyz="{axis}"/>'))
    with pytest.raises(PinbipedError, match="joint 'hip_joint': <axis xyz>"):
        Biped.from_urdf(str(urdf))
    assert main(["check", str(urdf)]) == 2
    assert words in capsys.readouterr().out


def test_metrics_of_a_walk_that_ends_at_its_touchdown():
    """A walk whose last sample is a touchdown (plan dgf --switch planned can end so): the last
    step's post-impact energy comes from the event, equal to the sample it would have been (was an
    IndexError in `plan dgf` and `metrics`; found by the CLI fuzzer)."""
    from dataclasses import replace

    import numpy as np

    from pinbiped import simulate
    from pinbiped.metrics import step_metrics

    b = Biped.from_urdf("compass")
    tr = simulate(b, None, b.default_state()[1], steps=2)
    keep = tr.step < 2
    cut = replace(tr, **{k: getattr(tr, k)[keep] for k in ("t", "q", "v", "tau", "contact", "step", "stance_x")})
    full, ended = step_metrics(b, tr), step_metrics(b, cut)
    assert len(ended) == len(full) == 2
    assert abs(ended[1].kinetic_post - full[1].kinetic_post) < 1e-12 * max(1.0, full[1].kinetic_post)
    assert np.isfinite(ended[1].loss_coefficient)


# ---------------------------------------------------------------------- check on other toolchains' robots
def _check_json(capsys, urdf):
    import json

    assert main(["init", str(urdf)]) == 0
    capsys.readouterr()
    code = main(["check", str(urdf), "--json"])
    out = capsys.readouterr().out
    assert code == 0, out
    return json.loads(out)


@pytest.mark.parametrize("doubled, pairs", [(True, {(1, 5), (2, 6), (3, 7), (4, 8)}), (False, set())])
def test_check_names_every_pair_of_coinciding_contacts(tmp_path, capsys, doubled, pairs):
    """A Drake-style wheel whose spokes are turned twice (joint rpy and collision origin, angles to
    4 decimals as xacro writes them): 8 spokes at 2k * 45 degrees give 4 toes, and check names all
    four pairs (the rounded angles put them 1.5e-5 m apart: only some were named)."""
    import re

    import foreign_urdf as F

    urdf = tmp_path / "wheel.urdf"
    urdf.write_text(F.drake_rimless_wheel(doubled=doubled))
    warnings = " | ".join(_check_json(capsys, urdf)["warnings"])
    found = {tuple(int(n) for n in m) for m in re.findall(r"contacts 'spoke(\d)_contact' and 'spoke(\d)_contact' are one point", warnings)}
    assert found == pairs


@pytest.mark.parametrize(
    "slip, words",
    [
        ({"inertia_scale": 1e6}, "inertia in kg mm^2 (a factor 1e6)?"),
        ({"inertia_scale": 1e9}, "inertia in g mm^2 (a factor 1e9)?"),
        ({"mass_scale": 1e3}, "mass in grams (a factor 1e3)?"),
        ({"izz": 1.0}, "break the triangle inequality (1 > 0.417 + 0.417)"),
    ],
)
def test_inertias_no_body_of_that_mass_and_size_has_are_named(slip, words):
    """Rod legs (5 kg, 1 m: 0.417 kg m^2) written in the wrong units, or with a moment no rigid body
    has: a warning for each leg naming the likely slip; the same robot written right, and point
    masses (the foreign compass), give none."""
    import foreign_urdf as F

    from pinbiped.diagnose import _inertia_warnings
    from pinbiped.urdf_read import read_urdf

    warnings = _inertia_warnings(read_urdf(F.rod_compass(**slip), is_text=True).urdf.robot)
    assert len(warnings) == 2 and all(words in w for w in warnings)
    assert {w.split("'")[1] for w in warnings} == {"left_leg", "right_leg"}
    for fine in (F.rod_compass(), F.compass(), F.kneed_compass()):
        assert _inertia_warnings(read_urdf(fine, is_text=True).urdf.robot) == []


def test_check_warns_about_a_unit_slip_in_one_run(tmp_path, capsys):
    import foreign_urdf as F

    urdf = tmp_path / "rods.urdf"
    urdf.write_text(F.rod_compass(inertia_scale=1e6))
    d = _check_json(capsys, urdf)
    assert sum("kg mm^2" in w for w in d["warnings"]) == 2 and d["problems"] == []


@pytest.mark.parametrize("hip_driven", [True, False])
def test_check_lists_passive_joints_and_their_springs(tmp_path, capsys, hip_driven):
    """Damping and friction on the hip, a Drake torsional spring on a knee: listed (not modelled),
    never an error; a joint no transmission names is passive."""
    import foreign_urdf as F

    text = F.toolchain_kneed_compass()
    if not hip_driven:
        text = text[: text.index('  <transmission name="HipTransmission"')] + "</robot>\n"
    urdf = tmp_path / "kneed.urdf"
    urdf.write_text(text)
    d = _check_json(capsys, urdf)
    assert d["passive_elements"] == {
        "hip": {"stiffness": 0.0, "rest": 0.0, "damping": 0.1, "friction": 0.05},
        "left_knee": {"stiffness": 2.5, "rest": 0.1, "damping": 0.0, "friction": 0.0},
    }
    w = next(w for w in d["warnings"] if w.startswith("passive joint elements"))
    assert "damping 0.1 N m s/rad, friction 0.05 N m on hip" in w and "spring k=2.5 N m/rad at 0.1 rad on left_knee" in w
    assert d["passive_joints"] == ([] if hip_driven else ["hip"])
    assert any(n == "passive joints (no <transmission> in the URDF): hip" for n in d["notes"]) != hip_driven
