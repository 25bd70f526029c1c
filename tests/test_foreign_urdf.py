"""URDFs from other toolchains load with no hand edits (``tests/foreign_urdf.py`` writes them):
``pinbiped init`` + ``pinbiped analyze`` give the bundled robots' gaits to 1e-8."""

import json
import re

import foreign_urdf as F
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pinbiped import Biped, PinbipedError
from pinbiped.cli import main
from pinbiped.urdf_read import read_urdf


def _cli_json(capsys, *argv):
    code = main([*argv, "--json"])
    out = capsys.readouterr().out
    assert code == 0, out
    return json.loads(out)


def _gait(capsys, robot, slope):
    d = _cli_json(capsys, "analyze", str(robot), "--slope", str(slope))
    mult = sorted((complex(*z) for z in d["multipliers"]), key=lambda z: (round(abs(z), 6), z.imag))
    return d["period"], d["step_length"], np.array(mult), np.array(d["fixed_point"])


@pytest.mark.parametrize(
    "case, text",
    [
        ("planar_root", F.compass(base="planar")),
        ("prismatic_chain", F.compass(base="prismatic", namespace=False)),
        ("floating_root", F.compass(base="floating", axis_sign=1)),
        ("ground_pin", F.compass(base="ground_pin")),
    ],
)
def test_foreign_compass_walks_the_bundled_gait(tmp_path, capsys, case, text):
    urdf = tmp_path / f"{case}.urdf"
    urdf.write_text(text)
    assert main(["init", str(urdf)]) == 0
    assert "the start state is the passive gait on slope 0.05 rad" in capsys.readouterr().err
    spec = Biped.from_urdf(urdf).spec
    assert spec.contacts == ("left_leg_contact", "right_leg_contact") and spec.actuated == ("hip",)
    assert spec.guard.fall_frame == "left_leg" and spec.guard.behind == "ignore"  # the root body, not `world`; no knees
    assert spec.view_names == ("theta_stance", "theta_swing") and ("left_leg", "right_leg") in spec.mirror
    slope = Biped.from_urdf("compass").slope
    mine = _gait(capsys, urdf, slope)
    ref = _gait(capsys, "compass", slope)
    for a, b in zip(mine, ref):
        np.testing.assert_allclose(a, b, atol=1e-8, rtol=0)


def test_foreign_rimless_wheel_drawn_in_xy_walks_the_bundled_gait(tmp_path, capsys):
    urdf = tmp_path / "wheel.urdf"
    urdf.write_text(F.rimless_wheel())
    assert main(["init", str(urdf)]) == 0
    capsys.readouterr()
    slope = Biped.from_urdf("rimless_wheel").slope
    mine = _gait(capsys, urdf, slope)
    ref = _gait(capsys, "rimless_wheel", slope)
    for a, b in zip(mine, ref):
        np.testing.assert_allclose(a, b, atol=1e-8, rtol=0)
    b = Biped.from_urdf(urdf)
    assert len(b.contacts) == 8 and len(b.pools) == 1  # spokes' frames point at the hub: one dynamics class
    assert any("another plane" in n for n in b.notes)


def test_kneed_compass_in_foreign_style_loads_with_its_knee_limits(tmp_path, capsys):
    """Masses on welded links, knees limited below at 0: the model has the masses where the file
    puts them and the knee limits, in the pinned model's sign convention."""
    urdf = tmp_path / "kneed.urdf"
    urdf.write_text(F.kneed_compass())
    assert main(["init", str(urdf)]) == 0
    capsys.readouterr()
    b = Biped.from_urdf(urdf)
    assert b.nq == 4 and abs(b.mass - (10 + 2 * 5 + 2 * 0.5)) < 1e-12
    assert b.spec.contacts == ("left_shank_contact", "right_shank_contact")
    assert set(b.spec.actuated) == {"hip", "left_knee", "right_knee"}
    cm = b.contacts[0]
    knee = cm.model.getJointId("left_knee")
    lo, hi = cm.model.lowerPositionLimit[cm.model.idx_qs[knee]], cm.model.upperPositionLimit[cm.model.idx_qs[knee]]
    assert sorted((abs(lo), abs(hi))) == [0.0, 2.5]


def test_reading_notes_say_what_was_tolerated():
    r = read_urdf(F.compass(base="prismatic"), is_text=True)
    text = " | ".join(r.notes)
    for needle in ("namespace", "unlimited", "point mass", "floating base", "rootx", "feet from the lowest geometry"):
        assert needle in text
    assert r.root == "left_leg" and r.transmitted == ("hip",)


def test_sphere_of_positive_radius_gives_its_lowest_point():
    r = read_urdf(F.compass(foot_radius=0.05), is_text=True)
    j = next(j for j in r.urdf.robot.joints if j.name == "left_leg_contact_joint")
    np.testing.assert_allclose(j.origin[:3, 3], [0, 0, -1.0], atol=1e-15)
    assert any("rolling is not modelled" in n for n in r.notes)


def test_urdfdom_noise_is_captured_and_its_cause_reported(capfd):
    """Pinocchio's urdfdom prints at C level: nothing reaches fd 2, its first cause is in the message."""
    from pinbiped.urdf_read import build_model

    with pytest.raises(PinbipedError) as err:
        build_model(F.compass(namespace=False), "raw.urdf")  # not read tolerantly: point masses lack <inertia>
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("raw.urdf") and "urdfdom: Inertial element must have inertia element" in msg
    Biped.from_urdf("talos")  # a big real robot loads quietly too
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize("kind", ["compass", "kneed_compass", "rimless_wheel"])
def test_init_start_state_is_the_passive_gait(tmp_path, capsys, kind):
    """init's start state is a limit cycle on the slope it found (not a state that merely takes a
    step): ten steps from it come back to it."""
    from pinbiped import simulate

    urdf = tmp_path / f"{kind}.urdf"
    urdf.write_text(getattr(F, kind)())
    assert main(["init", str(urdf)]) == 0
    assert "the start state is the passive gait on slope" in capsys.readouterr().err
    b = Biped.from_urdf(urdf)
    assert 0 < b.slope <= 0.1 and b.spec.x0 is not None
    c, x0 = b.default_state()
    tr = simulate(b, x0=x0, contact=c, steps=10)
    assert tr.n_steps == 10 and all(np.abs(e.x_post - x0).max() < 1e-7 for e in tr.events[1::2])


def test_a_robot_drawn_in_the_yz_plane_is_turned_and_walks_the_same(tmp_path, capsys):
    """The bundled compass with its hip about x (drawn in y-z): turned about z, the same gait."""
    from pathlib import Path

    src = Path(Biped.from_urdf("compass").urdf_path)
    urdf = tmp_path / "compass_yz.urdf"
    urdf.write_text(src.read_text().replace('<axis xyz="0 1 0"/>', '<axis xyz="1 0 0"/>'))
    (tmp_path / "compass_yz.toml").write_text(src.with_suffix(".toml").read_text())
    b = Biped.from_urdf(urdf)
    assert any("another plane" in n for n in b.notes)
    mine, ref = _gait(capsys, urdf, b.slope), _gait(capsys, "compass", b.slope)
    for x, y in zip(mine, ref):
        np.testing.assert_allclose(x, y, atol=1e-8, rtol=0)


# ---------------------------------------------------------------------- tolerant reading (issue "Real robots walk")
def _joint(reading, name):
    return next(j for j in reading.urdf.robot.joints if j.name == name)


def test_drake_and_rabbit_limits_read_as_their_toolchains_mean_them():
    """RABBIT's revolute hip without <limit> (urdfdom: 'does not specify limits') is unlimited;
    Drake's knees with <limit effort lower="0"/> (urdfdom: 'limit has no velocity') keep the stop
    at 0, on the continuous knee too, the open side at 1000 rad; urdfdom then accepts the file."""
    from pinbiped.urdf_read import build_model, urdf_xml

    r = read_urdf(F.toolchain_kneed_compass(), is_text=True)
    assert _joint(r, "hip").type == "continuous" and _joint(r, "hip").limit is None
    for knee in ("left_knee", "right_knee"):
        j = _joint(r, knee)
        assert j.type == "revolute" and (j.limit.lower, j.limit.upper) == (0.0, 1000.0)
        assert (j.limit.effort, j.limit.velocity) == (100.0, 1e9) and r.efforts[knee] == 100.0
    text = " | ".join(r.notes)
    assert "joint 'hip': revolute without <limit> read as unlimited (continuous)" in text
    assert "joint 'left_knee': one-sided limit: lower 0 kept, upper unlimited" in text and "velocity missing" in text
    model = build_model(urdf_xml(r.urdf), "toolchain_kneed_compass")
    k = model.getJointId("left_knee")
    assert (model.lowerPositionLimit[model.idx_qs[k]], model.upperPositionLimit[model.idx_qs[k]]) == (0.0, 1000.0)


@pytest.mark.parametrize(
    "limit, kept",
    [
        ('<limit lower="-Inf" upper="0.5" effort="1" velocity="1"/>', (-1000.0, 0.5)),
        ('<limit upper="-0.2" effort="1" velocity="1"/>', (-1000.0, -0.2)),
        ('<limit lower="0.3" upper="nan" effort="1" velocity="1"/>', (0.3, 1000.0)),
        ('<limit lower="-Inf" upper="Inf" effort="1" velocity="1"/>', None),
        ('<limit lower="-0.4" upper="0.6"/>', (-0.4, 0.6)),
    ],
)
@pytest.mark.parametrize("kind", ["revolute", "continuous"])
def test_one_sided_limits_keep_their_finite_side(kind, limit, kept):
    text = F.compass(namespace=False).replace('<joint name="hip" type="revolute">', f'<joint name="hip" type="{kind}">')
    text = text.replace('<limit lower="-Inf" upper="Inf" effort="Inf" velocity="Inf"/>', limit)
    j = _joint(read_urdf(text, is_text=True), "hip")
    if kept is None:
        assert j.type == "continuous" and j.limit.lower is None and j.limit.upper is None
    else:
        assert j.type == "revolute" and (j.limit.lower, j.limit.upper) == kept


def test_undeclared_world_transmission_forms_mimic_and_passive_elements():
    """Drake's undeclared `world` is declared, so its planar base is removed; Drake's and ROS-1's
    transmission forms (an unnamed <actuator>, no hardwareInterface) name their joints; a mimic
    joint is kept with its master; damping, friction and Drake's torsional spring are read."""
    r = read_urdf(F.toolchain_kneed_compass(mimic=True), is_text=True)
    assert r.root == "left_thigh" and r.removed_base == ("floating_base",)
    assert any("link 'world' named by a joint but not declared" in n for n in r.notes)
    assert r.transmitted == ("left_knee", "right_knee", "hip") and r.has_transmissions
    assert r.actuated_in_file("hip") and not r.actuated_in_file("floating_base")
    assert r.mimic == {"right_knee": ("left_knee", -1.0, 0.1)}
    assert r.passive == {
        "hip": {"stiffness": 0.0, "rest": 0.0, "damping": 0.1, "friction": 0.05},
        "left_knee": {"stiffness": 2.5, "rest": 0.1, "damping": 0.0, "friction": 0.0},
    }
    assert _joint(r, "right_knee").mimic.joint == "left_knee"  # kept on the joint too


def test_transmission_joint_named_by_its_text_and_bad_passive_values_are_notes():
    text = F.toolchain_kneed_compass().replace('<joint name="hip"/><actuator>', "<joint>hip</joint><actuator>")
    text = text.replace('damping="0.1" friction="0.05"', 'damping="a lot" friction="0.05"')
    r = read_urdf(text, is_text=True)
    assert "hip" in r.transmitted and r.passive["hip"]["damping"] == 0.0 and r.passive["hip"]["friction"] == 0.05
    assert any("not numbers ignored: <dynamics damping>='a lot' on 'hip'" in n for n in r.notes)


@pytest.mark.parametrize(
    "old, new, words",
    [
        ('multiplier="-1"', 'multiplier="twice"', "joint 'right_knee' <mimic multiplier='twice'>: not a number"),
        ('multiplier="-1"', 'multiplier="inf"', "<mimic multiplier='inf'>: must be a finite number"),
        ('lower="0"/>', 'lower="zero"/>', "joint 'left_knee' <limit lower='zero'>: not a number"),
    ],
)
def test_bad_mimic_or_limit_numbers_are_one_line_errors(old, new, words):
    with pytest.raises(PinbipedError) as err:
        read_urdf(F.toolchain_kneed_compass(mimic=True).replace(old, new, 1), is_text=True)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_mimic_of_no_joint_is_an_independent_joint():
    r = read_urdf(F.toolchain_kneed_compass(mimic=True).replace('mimic joint="left_knee"', 'mimic joint="nowhere"'), is_text=True)
    assert r.mimic == {} and any("'right_knee': <mimic joint='nowhere'> names no other joint" in n for n in r.notes)


def test_other_toolchains_small_liberties():
    """Commas between numbers (rgba="0.9297, 0.7930, 0.6758 1"), a <visual> whose geometry is
    commented out, and a drake: prefix never declared: read, each with its note."""
    text = F.compass(namespace=False).replace('rgba="0.6 0.6 0.6 1"', 'rgba="0.6, 0.6, 0.6, 1"')
    text = text.replace('<link name="right_leg">', '<link name="right_leg"><visual><origin xyz="0 0 0"/></visual>')
    text = text.replace('<joint name="hip" type="revolute">', '<joint name="hip" type="revolute"><drake:rotor_inertia value="0.1"/>')
    r = read_urdf(text, is_text=True)
    text = " | ".join(r.notes)
    assert "commas in ['rgba']" in text and "without a geometry dropped: ['right_leg/visual']" in text and "prefix(es) ['drake']" in text
    grey = next(m for m in r.urdf.robot.materials if m.name == "grey")
    assert list(grey.color.rgba) == [0.6, 0.6, 0.6, 1.0]
    assert len(next(lk for lk in r.urdf.robot.links if lk.name == "right_leg").visuals) == 1


def _pinned_dynamics(reading):
    import pinocchio as pin

    from pinbiped.urdf_read import build_model, urdf_xml

    model = build_model(urdf_xml(reading.urdf), "x")
    data = model.createData()
    q = pin.integrate(model, pin.neutral(model), np.full(model.nv, 0.4))
    return model.nv, sum(i.mass for i in model.inertias), pin.crba(model, data, q).copy(), pin.computeGeneralizedGravity(model, data, q)


@pytest.mark.parametrize("kind", ["compass", "rimless_wheel"])
def test_a_massive_ground_body_above_a_pin_to_world_is_not_the_robot(kind):
    """base (1 kg, a ground box) -> fixed -> world -> unactuated continuous pin -> the robot: once
    kept, the base hung as a pendulum on the pin; now removed like any floating base, the same
    dynamics as the robot written with a planar base."""
    make = getattr(F, kind)
    pinned, planar = (read_urdf(make(base=b), is_text=True) for b in ("ground_pin", "planar"))
    assert pinned.removed_base == ("base_to_world", "pivot") and pinned.root == planar.root
    assert any("their mass is a ground/world body's, not the robot's (base 1 kg)" in n for n in pinned.notes)
    mine, ref = _pinned_dynamics(pinned), _pinned_dynamics(planar)
    assert mine[0] == ref[0] and mine[1] == ref[1]
    np.testing.assert_allclose(mine[2], ref[2], atol=1e-12)
    np.testing.assert_allclose(mine[3], ref[3], atol=1e-12)


@pytest.mark.parametrize(
    "change, removed, mass",
    [
        (('"world"', '"mount"'), (), 21.0),  # a massive root, no ground body (no world below it, not named so): kept whole
        (("</robot>", '<transmission name="t"><joint name="pivot"/><actuator name="m"/></transmission></robot>'), ("base_to_world",), 20.0),
        (
            ('<axis xyz="0 1 0"/></joint>\n  <link name="left_leg"', '<axis xyz="1 0 0"/></joint>\n  <link name="left_leg"'),
            ("base_to_world",),
            20.0,
        ),
    ],
    ids=["no_ground_body", "driven_pin", "off_axis_pin"],
)
def test_a_pin_that_may_be_the_robots_is_kept(change, removed, mass):
    """The pin stays when driven (a transmission) or off the robot's joint axis, and so does a
    massive root that nothing marks as ground; a body above ``world`` is ground all the same."""
    text = F.compass(base="ground_pin", axis_sign=1).replace(*change)
    assert text != F.compass(base="ground_pin", axis_sign=1)
    r = read_urdf(text, is_text=True)
    assert "pivot" in {j.name for j in r.urdf.robot.joints} and r.removed_base == removed
    assert abs(sum(lk.inertial.mass for lk in r.urdf.robot.links if lk.inertial is not None) - mass) < 1e-12


@pytest.mark.parametrize(
    "rel, root",
    [("bolt_description/robots/bolt.urdf", "base_link"), ("talos_data/robots/talos_reduced.urdf", "base_link")],
)
def test_robots_rooted_at_their_pelvis_are_not_stripped(rel, root):
    example_robot_data = pytest.importorskip("example_robot_data")
    r = read_urdf(f"{example_robot_data.getModelPath(rel)}/{rel}")
    assert r.root == root and r.removed_base == ()


# ---------------------------------------------------------------------- real robots
HUMANOIDS = {
    "romeo": "romeo_description/urdf/romeo.urdf",
    "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "icub": "icub_description/robots/icub.urdf",
}


@pytest.mark.parametrize("name", sorted(HUMANOIDS))
def test_humanoids_init_then_check_in_one_run_each(tmp_path, capsys, name):
    """Straight from example-robot-data, no edits: init writes the spec, check passes at once; the
    contacts are sole frames (g1: the centre of the four sole spheres) and the pinned DOF printed."""
    example_robot_data = pytest.importorskip("example_robot_data")
    rel = HUMANOIDS[name]
    urdf = f"{example_robot_data.getModelPath(rel)}/{rel}"
    spec = tmp_path / f"{name}.toml"
    assert main(["init", urdf, "--out", str(spec)]) == 0
    assert "no passive gait" in capsys.readouterr().err  # a humanoid's torso falls: walk finds it a powered gait
    assert main(["check", str(spec)]) == 0
    out = capsys.readouterr().out
    assert "problems:" not in out
    dof = int(next(line.split()[1] for line in out.splitlines() if line.startswith("dof_pinned")))
    assert dof >= 7  # ankle + hip pitch, knee, ankle pitch of each leg, at least
    d = _cli_json(capsys, "check", str(spec))
    assert len(d["contacts"]) == 2 and all("sole" in c for c in d["contacts"])
    assert d["dof_pinned"] == dof
    b = Biped.from_urdf(spec)
    actuated = set(b.spec.actuated)
    assert any("knee" in a.lower() for a in actuated) and not set(b.spec.reduction) & actuated
    for j in b.load_urdf().robot.joints:  # every joint left movable turns about y (world frame, zero pose)
        if j.type != "fixed":
            assert abs(abs(j.axis[1]) - 1) < 1e-9, j.name
    from pinbiped import simulate

    c, x0 = b.default_state()  # it stands, legs split, upright, at rest, the stance knee at its stop
    assert np.abs(x0[b.nq :]).max() == 0
    tr = simulate(b, x0=x0, contact=c, steps=1, t_max=0.05)
    assert tr.status == "ok" and np.isfinite(tr.q).all()


def test_icub_knees_with_local_axis_minus_z_stay_movable():
    """iCub's knee axis is -z in the knee's own frame and y in the world: not locked."""
    from pinbiped.init_spec import guess_spec

    example_robot_data = pytest.importorskip("example_robot_data")
    rel = HUMANOIDS["icub"]
    spec = guess_spec(f"{example_robot_data.getModelPath(rel)}/{rel}")
    assert {"l_knee", "r_knee", "l_hip_pitch", "r_ankle_pitch"} <= set(spec["actuated"])
    assert "l_knee" not in spec.get("reduction", {}) and "l_hip_roll" in spec["reduction"]
    assert ["l_knee", "r_knee"] in spec["mirror"] or ["l_sole", "r_sole"] in spec["mirror"]


def test_mirror_pairs_with_side_prefixes():
    from pinbiped.sides import mirror_pairs as _mirror_pairs

    pairs = _mirror_pairs({"LHipPitch", "RHipPitch", "l_sole", "r_sole", "leg_a", "leg_b", "Torso"})
    assert ["LHipPitch", "RHipPitch"] in pairs and ["l_sole", "r_sole"] in pairs and ["leg_a", "leg_b"] in pairs
    assert not any("Torso" in p for p in pairs)


# ---------------------------------------------------------------------- check
def test_check_lists_every_problem_in_one_run(tmp_path, capsys):
    """Two off-plane joints and two bad spec keys: all four in one run, each with its fix, exit 2."""
    text = F.kneed_compass(namespace=False)
    for j, old, new in (
        ("left_knee", '<axis xyz="0 -1 0"/>', '<axis xyz="1 0 0"/>'),
        ("hip", '<axis xyz="0 1 0"/>', '<axis xyz="0 0 1"/>'),
    ):
        i = text.index(f'<joint name="{j}"')
        k = text.index(old, i)
        text = text[:k] + new + text[k + len(old) :]
    urdf = tmp_path / "bad.urdf"
    urdf.write_text(text)
    assert main(["init", str(urdf)]) == 0
    capsys.readouterr()
    import tomllib

    import tomli_w

    spec = tomllib.loads((tmp_path / "bad.toml").read_text())
    assert spec["reduction"] == {"left_knee": 0.0, "hip": 0.0}  # init locks them
    spec["reduction"] = {"no_joint": 0.0}
    spec["guard"]["fall_frame"] = "nowhere"
    (tmp_path / "bad.toml").write_text(tomli_w.dumps(spec))
    assert main(["check", str(urdf)]) == 2
    cap = capsys.readouterr()
    problems = [line for line in cap.out.splitlines() if line.startswith("  - ") and "problem" not in line]
    text_out = cap.out
    assert "'left_knee = 0.0' in the spec's [reduction]" in text_out and "'hip = 0.0' in the spec's [reduction]" in text_out
    assert "guard.fall_frame: 'nowhere'" in text_out and "[reduction]: 'no_joint'" in text_out
    assert len(problems) >= 4 and cap.err.count("\n") == 1 and "4 problem(s)" in cap.err


def test_check_lists_every_spec_format_problem_too(tmp_path, capsys):
    urdf = tmp_path / "c.urdf"
    urdf.write_text(F.compass())
    (tmp_path / "c.toml").write_text('contacts = "left_leg_contact"\ngravity = -1\n[guard]\nbehind = "maybe"\n[initial]\nx0 = "fast"\n')
    assert main(["check", str(urdf)]) == 2
    cap = capsys.readouterr()
    for needle in ("contacts: expected a list", "gravity", "guard.behind", "initial.x0"):
        assert needle in cap.out
    assert "4 problem(s)" in cap.err and cap.err.count("\n") == 1


def test_check_warns_about_contacts_on_a_joint_axis(tmp_path, capsys):
    """Contacts at the hip (a welded mass link) are what a naive guess picks: check says so."""
    urdf = tmp_path / "c.urdf"
    urdf.write_text(F.compass())
    (tmp_path / "c.toml").write_text('name = "c"\ncontacts = ["hip_mass", "right_leg_mass"]\n')
    assert main(["check", str(urdf), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    w = " | ".join(d["warnings"])
    assert "'hip_mass' lies on the axis of joint 'hip'" in w
    assert "'right_leg_mass' is not the lowest point" in w and "right_leg_contact" in w


def test_check_shows_joint_limits_and_a_run_reports_violating_them(tmp_path, capsys):
    """Knees limited to [0, 2.5] rad: check lists them; a passive run bends a knee past 0 and
    the run's metrics say by how much and when, in the URDF's sign."""
    urdf = tmp_path / "k.urdf"
    urdf.write_text(F.kneed_compass())
    assert main(["init", str(urdf)]) == 0
    spec = urdf.with_suffix(".toml")
    text = spec.read_text().split("\n# knees (a URDF stop")[0]  # knees free (init wrote them lockable), on slope 0.05
    spec.write_text(re.sub(r"\nslope = [0-9.]+\n", "\nslope = 0.05\n", text))
    capsys.readouterr()
    d = _cli_json(capsys, "check", str(urdf))
    assert d["joint_limits"]["left_knee"] == [0.0, 2.5] and d["joint_limits"]["hip"] is None
    x0 = "-0.2,-0.2,0.2,0.2,0.8,0.8,0.8,2.0"  # the swing thigh fast: its knee bends past its stop
    code = main(["simulate", str(urdf), "--steps", "1", "--t-max", "0.4", "--x0", x0, "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert code in (0, 1)
    from pinbiped import simulate
    from pinbiped.metrics import joint_limit_violations

    b = Biped.from_urdf(urdf)
    tr = simulate(b, x0=np.array([float(v) for v in x0.split(",")]), steps=1, t_max=0.4)
    viol = joint_limit_violations(b, tr)
    assert rep["joint_limit_violations"] == json.loads(json.dumps(viol))
    assert viol and {v["joint"] for v in viol} <= {"left_knee", "right_knee"}
    # the excursion, recomputed from the URDF's own joint angle: angle = axis_y (shank pitch - thigh pitch), the
    # axis as read (the knees bend the feet forward in the file's +x: the robot is turned to face its -x)
    cm = b.contacts[0]
    rows = np.flatnonzero(tr.contact == 0)
    i_sh, i_th = b.pitch_links.index("left_shank"), b.pitch_links.index("left_thigh")
    pitches = cm.link_P @ tr.q[rows].T + cm.link_c[:, None]
    axis_y = next(j.axis[1] for j in b.load_urdf().robot.joints if j.name == "left_knee")
    knee = axis_y * (pitches[i_sh] - pitches[i_th])
    worst = max(0.0, -knee.min(), knee.max() - 2.5)
    left = next((v for v in viol if v["joint"] == "left_knee"), None)
    if worst > 1e-9:
        assert left is not None and abs(left["excess"] - worst) < 1e-9
    # the bundled compass, inside its limits, reports none
    tr = simulate(Biped.from_urdf("compass"), steps=2)
    assert joint_limit_violations(Biped.from_urdf("compass"), tr) == []


# ---------------------------------------------------------------------- saved walks
def test_view_from_another_folder_and_a_changed_file_warns(tmp_path, capsys, monkeypatch):
    from dataclasses import replace

    from pinbiped import Trajectory

    walk_dir = tmp_path / "walks"
    walk_dir.mkdir()
    (walk_dir / "robot.urdf").write_text(F.compass())
    monkeypatch.chdir(walk_dir)
    assert main(["init", "robot.urdf"]) == 0
    assert main(["simulate", "robot.urdf", "--steps", "1", "--out", "w.npz"]) == 0
    capsys.readouterr()
    tr = Trajectory.load(walk_dir / "w.npz")
    assert tr.urdf == str((walk_dir / "robot.urdf").resolve()) and len(tr.urdf_sha256) == 64
    # a relative path (as older files have) is read against the walk file's folder
    replace(tr, urdf="robot.urdf").save(walk_dir / "rel.npz")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "robot.urdf").write_text(F.compass(m=7.0))  # same name, another robot
    (elsewhere / "robot.toml").write_text((walk_dir / "robot.toml").read_text())
    monkeypatch.chdir(elsewhere)
    for f in ("w.npz", "rel.npz"):
        assert main(["view", str(walk_dir / f), "--html", str(elsewhere / "v.html")]) == 0
        err = capsys.readouterr().err
        assert "warning" not in err and (elsewhere / "v.html").stat().st_size > 10_000
    # the walk's own URDF edited: a warning, and the walk is still shown
    (walk_dir / "robot.urdf").write_text(F.compass(m=6.0))
    assert main(["view", str(walk_dir / "w.npz"), "--html", str(elsewhere / "v.html")]) == 0
    assert "warning" in capsys.readouterr().err


def test_learn_ilc_saves_the_urdf_and_view_shows_it_from_elsewhere(tmp_path, capsys, monkeypatch):
    """``learn ilc`` on a URDF robot: learned.npz records the absolute path and text hash, and
    ``view`` of it from another folder loads that file (it used to record only the robot's name)."""
    import hashlib

    from pinbiped import Trajectory

    (tmp_path / "robot").mkdir()
    urdf = tmp_path / "robot" / "c.urdf"
    urdf.write_text(F.compass())
    monkeypatch.chdir(tmp_path / "robot")
    assert main(["init", "c.urdf"]) == 0
    assert main(["learn", "ilc", "c.urdf", "--iterations", "2", "--ankle-torque", "--out", "ilc"]) in (0, 1)
    tr = Trajectory.load(tmp_path / "robot" / "ilc" / "learned.npz")
    assert tr.urdf == str(urdf.resolve()) and tr.urdf_sha256 == hashlib.sha256(urdf.read_bytes()).hexdigest()
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    assert main(["view", "robot/ilc/learned.npz", "--html", "v.html"]) == 0
    assert "warning" not in capsys.readouterr().err and (tmp_path / "v.html").stat().st_size > 10_000


def test_a_trajectory_built_from_a_biped_records_its_urdf(tmp_path):
    from pinbiped import Trajectory, simulate

    b = Biped.from_urdf("compass")
    tr = simulate(b, steps=1)
    tr.save(tmp_path / "a.npz")
    back = Trajectory.load(tmp_path / "a.npz")
    assert back.robot == "compass" and back.urdf_sha256 == b.urdf_sha256 and back.urdf.endswith("compass.urdf")
    t2 = Trajectory(b, b.slope, tr.t, tr.q, tr.v, tr.tau, tr.contact, tr.step, tr.stance_x)
    assert t2.robot == "compass" and t2.urdf == back.urdf


# ---------------------------------------------------------------------- fuzzing
_STYLE = st.fixed_dictionaries(
    {
        "kind": st.sampled_from(["compass", "kneed", "wheel"]),
        "base": st.sampled_from(["planar", "prismatic", "floating", "none"]),
        "namespace": st.booleans(),
        "mass": st.sampled_from([5.0, 0.0, -1.0, float("inf"), float("nan"), 1e-9]),
        "length": st.sampled_from([1.0, 0.0, -1.0, 1e6]),
        "radius": st.sampled_from([0.0, 0.05, -0.1]),
        "spokes": st.integers(0, 9),
        "knee_lower": st.sampled_from([0.0, -0.5, float("inf"), float("-inf"), float("nan")]),
        "cut": st.integers(0, 4000),
        "garbage": st.sampled_from(["", "<", "&", "<link/>", '<joint name="x" type="planar"/>', 'xmlns:foo="bar"', "Inf"]),
    }
)


def _fuzzed(style: dict) -> str:
    if style["kind"] == "compass":
        text = F.compass(base=style["base"], namespace=style["namespace"], m=style["mass"], l=style["length"], foot_radius=style["radius"])
    elif style["kind"] == "kneed":
        text = F.kneed_compass(
            base=style["base"], namespace=style["namespace"], mT=style["mass"], lS=style["length"], knee_lower=style["knee_lower"]
        )
    else:
        text = F.rimless_wheel(spokes=style["spokes"], M=style["mass"], l=style["length"], namespace=style["namespace"], base=style["base"])
    cut = min(style["cut"], len(text))
    return text[:cut] + style["garbage"] + text[cut:]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(style=_STYLE)
def test_fuzzed_foreign_urdfs_never_give_a_traceback(tmp_path, capsys, style):
    """init, check and a short simulate on mutated foreign-style URDFs: exit 0, 1 or 2, never a traceback."""
    urdf = tmp_path / "fuzz.urdf"
    urdf.write_text(_fuzzed(style))
    for argv in (["init", str(urdf), "--force"], ["check", str(urdf)], ["simulate", str(urdf), "--steps", "1", "--t-max", "0.2"]):
        try:
            code = main(argv)
        except PinbipedError:  # pragma: no cover - main turns these into exit 2
            code = 2
        err = capsys.readouterr().err
        assert code in (0, 1, 2) and "Traceback" not in err
        if code == 2:
            assert err.strip().splitlines()[-1].startswith("pinbiped: error:")
        if argv[0] == "init" and code != 0:
            break
