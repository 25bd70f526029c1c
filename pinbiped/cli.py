"""The ``pinbiped`` command. Every subcommand has ``--help``; ``--json`` prints one JSON object on
stdout; bad input prints one line on stderr and exits with code 2."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from .errors import PinbipedError
from .interrupts import caused_by_interrupt, import_holding_sigint, interrupted
from .options import SimOptions


def _floats(text: str) -> list[float]:
    items = text.replace(" ", "").split(",")
    if "" in items:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers with none left out, got '{text}'")
    try:
        vals = [float(v) for v in items]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got '{text}'") from None
    return vals


def _count(text: str) -> float:
    """A count as typed (``1e3`` too); the API's check refuses fractions and names the valid range."""
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got '{text}'") from None


def _updates(text: str) -> int:
    """An ILC update budget: a whole number from 1 to the learner's cap."""
    from pinbiped.controllers.ilc import MAX_ITERATIONS

    from .validate import integer

    try:
        return integer("iterations", _count(text), 1, MAX_ITERATIONS)
    except PinbipedError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _progress(total: int | None, unit: str, quiet: bool, desc: str | None = None):
    """A progress bar on stderr for runs longer than a second (none with --json)."""
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, desc=desc, disable=quiet, delay=1.0, leave=False, file=sys.stderr)


def _print_json(obj) -> None:
    def default(o):
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, np.generic):
            return o.item()
        raise TypeError(type(o).__name__)

    json.dump(_finite(obj), sys.stdout, default=default, allow_nan=False)
    sys.stdout.write("\n")


def _finite(obj):
    """JSON has no NaN or Infinity: non-finite numbers are printed as null."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _finite(obj.tolist())
    if isinstance(obj, (float, np.floating)) and not math.isfinite(obj):
        return None
    return obj


def _table(rows: list[list], header: list[str]) -> str:
    cells = [header] + [[f"{c:.6g}" if isinstance(c, float) else str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _show(args, walks, title: str) -> None:
    """Write ``--html FILE`` and/or serve ``--serve`` for a list of (biped, trajectory)."""
    html, serve = getattr(args, "html", None), getattr(args, "serve", False)
    if not html and not serve:
        return
    from .viz.scene import gait_scene, live_visualizer, recording_visualizer, write_html

    opts = {
        "speed": args.speed,
        "strobe": args.strobe,
        "side_by_side": args.side_by_side,
        "ghost": args.ghost,
        "stick": args.stick,
        "camera": args.camera,
    }
    if html:
        vis = recording_visualizer()
        gait_scene(vis, walks, **opts)
        path = write_html(vis, html, title)
        print(f"viewer page written to {path} (open it in a browser: file://{path.resolve()})", file=sys.stderr)
    if serve:
        host = getattr(args, "host", "127.0.0.1")
        if host != "127.0.0.1":
            print(f"pinbiped: warning: --host {host}: the viewer is open to every machine that can reach that address", file=sys.stderr)
        vis = live_visualizer(host)
        gait_scene(vis, walks, **opts)
        import time

        try:  # the URL is printed inside: a Ctrl-C the moment it is seen ends the server cleanly (exit 0)
            print(f"meshcat viewer at {vis.url()} ; Ctrl-C to stop", file=sys.stderr)
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            from .interrupts import forget

            forget()  # the viewer's end, asked for: exit 0
        finally:
            proc = getattr(vis.window, "server_proc", None)
            if proc is not None:
                proc.terminate()


def _out_file(path: str | None, suffix: str, flag: str, force: bool = True) -> Path | None:
    """The file an --out option will write (its real name), checked before the run."""
    from .validate import output_file

    return None if path is None else output_file(path, suffix, flag, force)


def _view_options(args) -> None:
    """Check the viewer's options (and --html's file) before any work."""
    from .validate import view_options

    for flag in ("html", "out", "checkpoint", "save_plan", "png"):  # a file option given as '' names no file
        if getattr(args, flag, None) == "":
            raise PinbipedError(f"--{flag.replace('_', '-')} needs a file name, got ''")

    if getattr(args, "html", None) or getattr(args, "serve", False):
        view_options(args.speed, args.strobe, args.side_by_side)
    if getattr(args, "host", "127.0.0.1") != "127.0.0.1" and not getattr(args, "serve", False):
        raise PinbipedError("--host is the address of --serve's viewer: give --serve too")
    if getattr(args, "html", None):
        _out_file(args.html, Path(args.html).suffix, "--html")


def _view_args(p: argparse.ArgumentParser, default_html: str | None = None) -> None:
    p.add_argument("--html", default=default_html, metavar="FILE", help="write a self-contained HTML viewer page of the walk")
    p.add_argument("--serve", action="store_true", help="start a meshcat server on localhost and keep it until Ctrl-C")
    p.add_argument(
        "--host",
        default="127.0.0.1",
        metavar="ADDRESS",
        help="the address --serve's page listens on (default 127.0.0.1: this machine only; 0.0.0.0: every interface)",
    )
    p.add_argument("--speed", type=float, default=1.0, help="animation speed, 0.01..100 (0.5 = half real time)")
    p.add_argument("--strobe", type=_count, default=0, help="also draw N still poses, 0..200 (a stick diagram)")
    p.add_argument("--side-by-side", type=float, default=0.0, metavar="M", help="several walks: spacing [m] across (0: overlaid)")
    p.add_argument("--ghost", action="store_true", help="several walks: draw all but the first half transparent")
    p.add_argument("--stick", action="store_true", help="stick figures even for robots with URDF meshes")
    p.add_argument("--camera", choices=["follow", "whole"], default="follow", help="follow the robot (default) or frame the whole walk")


# ---------------------------------------------------------------------- subcommands
def cmd_robots(args) -> int:
    from .robot import bundled_robots, robot_summary

    rows = [{"name": name, "source": "bundled", **robot_summary(name)} for name in bundled_robots()]
    if args.json:
        _print_json({"robots": rows})
    else:
        print(
            _table(
                [[r["name"], r["source"], r["dof"], r["mass"], ", ".join(r["contacts"])] for r in rows],
                ["robot", "source", "dof", "mass [kg]", "contacts"],
            )
        )
    return 0


def _simulate_args(p: argparse.ArgumentParser, rtol: float = 1e-11) -> None:
    p.add_argument("robot", help="bundled robot name (see `pinbiped robots`) or a .urdf path with its .toml spec beside it")
    p.add_argument("--slope", type=float, default=None, help="ground slope [rad], downhill toward +x (default: the spec's)")
    p.add_argument("--x0", type=_floats, default=None, help="initial state in paper coordinates, comma-separated (default: the spec's)")
    p.add_argument("--contact", default=None, help="initial stance contact frame (default: the spec's)")
    p.add_argument("--integrator", choices=["adaptive", "rk4"], default="adaptive", help="DOP853 with error control, or fixed-step RK4")
    p.add_argument("--dt", type=float, default=2e-3, help="RK4 step [s] (default 2e-3)")
    p.add_argument("--rtol", type=float, default=rtol, help=f"adaptive tolerance (relative and absolute, default {rtol:g})")


def cmd_simulate(args) -> int:
    from . import validate
    from .metrics import joint_limit_violations
    from .simulate import simulate

    steps = validate.steps(args.steps, "--steps")
    options = SimOptions(method=args.integrator, dt=args.dt, rtol=args.rtol, atol=args.rtol)
    out = _out_file(args.out, ".npz", "--out")
    biped = _load_for(args)
    ctrl, x0, contact = _controller_and_start(biped, args)
    with _progress(steps, "step", args.json) as bar:
        tr = simulate(biped, ctrl, x0=x0, contact=contact, steps=steps, t_max=args.t_max, options=options, progress=bar)
    if out:
        tr.save(out)
    _show(args, [(biped, tr)], f"{biped.name} walk")
    steps = tr.steps_summary()
    limits = joint_limit_violations(biped, tr)
    if args.json:
        _print_json(
            {
                "robot": biped.name,
                "slope": biped.slope,
                "status": tr.status,
                "reason": tr.reason,
                "state_names": biped.view_names,
                "steps": steps,
                "joint_limit_violations": limits,
                "out": str(out) if out else None,
            }
        )
    else:
        print(f"{biped.name} on slope {biped.slope:g} rad, state {biped.view_names}")
        print(
            _table(
                [
                    [i + 1, s["t_impact"], s["period"], s["step_length"], s["energy_lost"], " ".join(f"{x:+.5f}" for x in s["x_post"])]
                    for i, s in enumerate(steps)
                ],
                ["step", "t [s]", "period [s]", "length [m]", "lost [J]", "post-impact state"],
            )
        )
        print(f"status: {tr.status} ({tr.reason})")
        for r in limits:
            print(
                f"joint limit: {r['joint']} left [{r['lower']:g}, {r['upper']:g}] rad by up to {r['excess']:.4g} rad "
                f"(first at t = {r['t']:.4f} s)"
            )
        if out:
            print(f"trajectory written to {out}")
    return 0 if tr.status == "ok" else 1


def _param(text: str) -> tuple[str, object]:
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got '{text}'")
    low = value.strip().lower()
    if low in ("true", "false"):
        return name, low == "true"
    try:
        return name, float(value)
    except ValueError:
        return name, value


VPDW_FLAGS = {"theta_h": "theta_h", "t_set": "tset", "phi": "phi", "zeta": "zeta", "coupled": "coupled"}  # parameter: flag


def _given(value) -> bool:
    """Whether a flag was given: not its default None or False (0.0 is a value: `--tset 0` is refused, not dropped)."""
    return value is not None and value is not False


def controller_params(args) -> dict:
    """The controller's keyword parameters: the vpdw shorthand flags given, then every --param."""
    params = {}
    if args.controller == "vpdw":
        params = {k: getattr(args, f) for k, f in VPDW_FLAGS.items() if _given(getattr(args, f))}
    else:
        given = [f"--{f.replace('_', '-')}" for f in VPDW_FLAGS.values() if _given(getattr(args, f))]
        if given:
            raise PinbipedError(f"{', '.join(given)} belong to --controller vpdw, not '{args.controller}'; use --param NAME=VALUE")
    params.update(dict(args.param or []))
    return params


def _controller_and_start(biped, args):
    """The chosen controller (from the registry) and the start: --x0 (on --contact), else the
    controller's own start on its contact, else the spec's (``controller.start_state``, as sweeps)."""
    from pinbiped.controllers.registry import make

    from .controller import start_state

    ctrl = make(args.controller, biped, controller_params(args))
    if args.x0 is not None:
        return ctrl, args.x0, args.contact
    c, x0 = start_state(biped, ctrl)
    return ctrl, x0, args.contact if args.contact is not None else biped.contacts[c].name


def _controller_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", default="passive", help="control law by name (default passive; `pinbiped controllers` lists them)")
    p.add_argument("--param", type=_param, action="append", metavar="NAME=VALUE", help="a controller parameter (repeat for several)")
    g = p.add_argument_group("vpdw (Asano & Luo): the robot walks on level ground unless --slope is given")
    g.add_argument("--theta-h", type=float, default=None, help="impact hip angle θ_H* [rad] (default 0.40)")
    g.add_argument("--tset", type=float, default=None, help="hip settling time T_set [s] (default 0.70)")
    g.add_argument("--phi", type=float, default=None, help="virtual slope φ [rad] (default 0.02)")
    g.add_argument("--zeta", type=float, default=None, help="energy-tracking gain ζ [1/s] (default 0: plain VPDW)")
    g.add_argument("--coupled", action="store_true", help="hip torque accounts for the ankle torque (exact impact posture)")


def cmd_controllers(args) -> int:
    """The controllers the registry knows (built in, or added through the entry-point group)."""
    from pinbiped.controllers.registry import ENTRY_POINT_GROUP, registrations

    rows = [{"name": n, "summary": r.summary, "batch": r.make_batch is not None} for n, r in registrations().items()]
    if args.json:
        _print_json({"controllers": rows, "entry_point_group": ENTRY_POINT_GROUP})
    else:
        print(_table([[r["name"], "yes" if r["batch"] else "no", r["summary"]] for r in rows], ["controller", "sweeps", "summary"]))
    return 0


def _load_for(args):
    """The robot, on level ground for the VPDW controller unless a slope is given."""
    from pinbiped.controllers.registry import registration

    from .robot import Biped

    slope = args.slope
    if slope is None and registration(args.controller).level_ground:
        slope = 0.0
    return Biped.from_urdf(args.robot, slope=slope)


def analysis_report(biped, fp, mu: float | None = None) -> dict:
    """The JSON-able summary of a fixed point: gait, stability and energetics."""
    from .metrics import has_ankle_motor, joint_limit_violations, step_metrics, summary

    m = summary(step_metrics(biped, fp.trajectory), mu=mu)
    has_ankle = has_ankle_motor(biped)
    return {
        "robot": biped.name,
        "slope": biped.slope,
        "state_names": biped.view_names,
        "fixed_point": fp.x.tolist(),
        "cycle": fp.cycle,
        "period": m["period"] * fp.cycle,
        "step_length": m["step_length"],
        "speed": m["speed"],
        "multipliers": [[float(z.real), float(z.imag)] for z in fp.multipliers],
        "max_abs_multiplier": float(np.abs(fp.multipliers).max()),
        "stable": fp.stable,
        "specific_resistance": m["specific_resistance"],
        "cost_of_transport": m["cost_of_transport"],
        "energy_lost_per_step": m["energy_lost"],
        "loss_coefficient": m["loss_coefficient"],
        "zmp_range": [m["zmp_min"], m["zmp_max"]] if has_ankle else None,
        "foot_length_needed": m["foot_length_needed"] if has_ankle else None,
        "normal_force_min": m["normal_force_min"],
        "friction_ratio_max": m["friction_ratio_max"],
        "contact_violations": m["contact_violations"],
        "joint_limit_violations": joint_limit_violations(biped, fp.trajectory),
        "newton_iterations": fp.iterations,
        "residual": fp.residual,
    }


def _repeat_cycle(biped, ctrl, fp, args):
    """A few periods of the gait, for viewing."""
    from .simulate import simulate

    return simulate(biped, ctrl, fp.x, contact=fp.contact, steps=max(4, 2 * fp.cycle), options=SimOptions(max_step=0.02))


def cmd_view(args) -> int:
    from .trajectory import Trajectory
    from .validate import walk

    if not args.html and not args.serve:
        raise PinbipedError("say where to show it: --html FILE and/or --serve")
    walks = []
    families = []  # the families of continuation points: a parametric robot's files live as long as its family
    for f in args.trajectories:
        if str(f).endswith(".parquet"):
            walks.append(_points_walk(f, args.point, families))
            continue
        tr = Trajectory.load(f)
        biped = _walk_biped(args, f, tr)
        walk(biped, tr, f"{f} (a walk of {tr.robot})")
        if not args.robot and tr.urdf_sha256 and biped.urdf_sha256 != tr.urdf_sha256:
            print(
                f"pinbiped: warning: {biped.urdf_path} is not the file {f} was walked on (its text hash differs); "
                "the walk is shown on it anyway (--robot picks another)",
                file=sys.stderr,
            )
        walks.append((biped, tr))
    _show(args, walks, "pinbiped")
    families.clear()
    return 0


def _walk_biped(args, path: str, tr):
    """The robot a saved walk was walked on (``--robot`` overrides): its recorded URDF and slope, its
    recorded spec (else the one beside that URDF), and the
    ankle torque ``learn ilc --ankle-torque`` added (recorded in the walk's metadata)."""
    from dataclasses import replace

    from .robot import Biped, walk_robot

    robot = args.robot or walk_robot(tr.robot, tr.urdf or tr.meta.get("urdf", ""), path)
    spec = None
    if not args.robot and tr.spec and Path(robot).suffix == ".urdf":
        beside = Path(robot).with_suffix(".toml")
        if Path(tr.spec).is_file():  # the spec it was walked with (walk's DIR/walk.toml, init --out elsewhere/)
            spec = tr.spec
        elif not beside.exists():
            raise PinbipedError(f"spec {tr.spec} recorded in {path} not found (and none beside {robot}); give --robot")
    biped = Biped.from_urdf(robot, spec=spec, slope=tr.slope)
    if tr.meta.get("ankle_actuated") and not biped.spec.ankle_actuated:
        biped = Biped.from_urdf(robot, spec=replace(biped.spec, ankle_actuated=True), slope=tr.slope)
    return biped


def cmd_metrics(args) -> int:
    """Per-step gait metrics of a saved walk (simulate/plan --out, learn ilc's learned.npz)."""
    from dataclasses import asdict

    from .metrics import has_ankle_motor, step_metrics, summary
    from .trajectory import Trajectory
    from .validate import walk

    tr = Trajectory.load(args.trajectory)
    if tr.n_steps == 0:
        raise PinbipedError(f"{args.trajectory}: the walk has no completed step (status {tr.status}: {tr.reason}); nothing to measure")
    biped = _walk_biped(args, args.trajectory, tr)
    walk(biped, tr, f"{args.trajectory} (a walk of {tr.robot})")
    steps = step_metrics(biped, tr)
    mean = summary(steps, mu=args.mu)
    ankle = has_ankle_motor(biped)
    doc = {
        "file": args.trajectory,
        "robot": biped.name,
        "slope": biped.slope,
        "status": tr.status,
        "reason": tr.reason,
        "ankle_motor": ankle,
        "steps": [asdict(m) for m in steps],
        "summary": mean,
    }
    if not ankle:  # no ZMP without an ankle motor
        for row in doc["steps"] + [mean]:
            row["zmp_min"] = row["zmp_max"] = None
        mean["foot_length_needed"] = None
    if args.json:
        _print_json(doc)
        return 0
    print(f"{args.trajectory}: {biped.name} on slope {biped.slope:g} rad, {tr.n_steps} steps, status {tr.status}")
    rows = [
        [
            k + 1,
            m.period,
            m.step_length,
            m.speed,
            m.energy_lost,
            m.work_abs,
            m.specific_resistance,
            f"{m.zmp_min:+.4f} .. {m.zmp_max:+.4f}" if ankle else "-",
            m.normal_force_min,
            m.joint_strikes,
        ]
        for k, m in enumerate(steps)
    ]
    header = ["step", "period [s]", "length [m]", "speed [m/s]", "lost [J]", "work |u| [J]", "spec. resist.", "ZMP [m]"]
    header += ["min R_z [N]", "strikes"]
    print(_table(rows, header))
    print(
        f"mean: period {mean['period']:.4g} s, step {mean['step_length']:.4g} m, speed {mean['speed']:.4g} m/s, "
        f"specific resistance {mean['specific_resistance']:.4g}, cost of transport {mean['cost_of_transport']:.4g}"
        + (f"; the ankle torque needs a foot {mean['foot_length_needed']:.4f} m long" if ankle else "")
    )
    for line in mean["contact_violations"]:
        print(f"contact: {line}")
    return 0


def cmd_analyze(args) -> int:
    from . import validate
    from .poincare import find_fixed_point

    if args.mu is not None:
        validate.friction(args.mu, "--mu (friction coefficient)")
    validate.integer("--cycle (steps per period)", args.cycle, 1, validate.MAX_CYCLE)
    options = SimOptions(method=args.integrator, dt=args.dt, rtol=args.rtol, atol=args.rtol, record=False)  # checked before the work
    biped = _load_for(args)
    ctrl, x0, contact = _controller_and_start(biped, args)
    fp = find_fixed_point(biped, ctrl, x0, contact=contact, cycle=args.cycle, options=options)
    rep = analysis_report(biped, fp, mu=args.mu)
    if args.controller == "vpdw":
        eq = ctrl.eq[0]
        rep.update(
            {
                "theta_dot_star_eq19": eq.theta_dot_star,
                "epsilon": eq.epsilon,
                "delta_e": eq.delta_e,
                "theta_dot_pre_simulated": float(fp.trajectory.events[-1].x_pre[2]),
            }
        )
    _show(args, [(biped, _repeat_cycle(biped, ctrl, fp, args))], f"{biped.name} periodic gait")
    if args.json:
        _print_json(rep)
        return 0
    print(
        f"{biped.name}, controller {args.controller}, slope {biped.slope:g} rad: "
        f"{'stable' if fp.stable else 'UNSTABLE'} {fp.cycle}-step gait"
    )
    rows = [[n, x] for n, x in zip(biped.view_names, fp.x)]
    rows += [
        ["period [s]", rep["period"]],
        ["step length [m]", rep["step_length"]],
        ["speed [m/s]", rep["speed"]],
        ["max |multiplier|", rep["max_abs_multiplier"]],
        ["specific resistance", rep["specific_resistance"]],
        ["energy lost per step [J]", rep["energy_lost_per_step"]],
        ["Newton iterations", fp.iterations],
        ["residual", fp.residual],
    ]
    if rep["zmp_range"]:
        rows.append(["ZMP range [m]", f"{rep['zmp_range'][0]:.4f} .. {rep['zmp_range'][1]:.4f}"])
        rows.append(["foot length needed [m]", f"{rep['foot_length_needed']:.4f}"])
    print(_table(rows, ["quantity", "value"]))
    print("multipliers: " + ", ".join(f"{z:.6g}" for z in fp.multipliers))
    return 0


def cmd_plan(args) -> int:
    """Hao et al.'s double generating function planner: plan, track, report."""
    from pinbiped.controllers.dgf import MAX_PLAN_STEPS, load_plan, paper_spec, run_plan

    from . import validate
    from .metrics import has_ankle_motor
    from .robot import Biped

    out = _out_file(args.out, ".npz", "--out")  # the outputs checked before the work
    plan_out = _out_file(args.save_plan, ".toml", "--save-plan")
    slope = args.slope if args.slope is not None else 0.0
    spec = load_plan(args.plan) if args.plan else None
    biped = Biped.from_urdf(args.robot, slope=slope, **({} if spec is None else {"gravity": spec.gravity}))
    if args.ankle_torque and not has_ankle_motor(biped):
        from dataclasses import replace

        biped = Biped.from_urdf(args.robot, spec=replace(biped.spec, ankle_actuated=True), slope=slope, gravity=biped.gravity)
    source = "file" if spec is not None else "paper" if biped.nq == 2 else "gait"
    if args.steps is not None and source != "gait":
        raise PinbipedError(f"--steps is for the default plan from a robot's own gait; {biped.name} walks the {source}'s plan")
    steps = validate.integer("--steps", 10 if args.steps is None else args.steps, 1, MAX_PLAN_STEPS)
    gait = None
    if source == "paper":  # Hao's compass: the paper's seven steps in its four coordinates
        spec = paper_spec()
        biped = Biped.from_urdf(args.robot, spec=biped.spec, slope=slope, gravity=spec.gravity)
    elif source == "gait":  # any other robot: steps of its own powered gait
        if not has_ankle_motor(biped):
            raise PinbipedError(
                f"{biped.name}: the DGF plan's inputs include a torque at the stance contact, and it has none; "
                "give --ankle-torque (the papers' flat foot) or declare `ankle_actuated = true` in the spec"
            )
        from pinbiped.controllers.dgf_gait import plan_from_gait
        from pinbiped.controllers.gait_opt import find_powered_gait

        with _progress(None, "iteration", args.json, "searching the robot's gait") as bar:
            try:
                gait = find_powered_gait(biped, slope=slope, progress=bar)
            except PinbipedError as exc:
                raise PinbipedError(f"no default plan for {biped.name} (its own gait): {exc}; or give --plan FILE.toml") from None
        spec = plan_from_gait(biped, gait, steps=steps)
    if plan_out is not None:
        from pinbiped.controllers.dgf_gait import plan_toml

        from .atomic import write_text_atomically

        write_text_atomically(plan_out, plan_toml(spec))
    res = run_plan(biped, spec, switch=args.switch)
    tr = res.trajectory
    keys = ("x0", "xf", "t0", "tf", "plan_max_abs_u", "tracked_max_abs_u", "max_tracking_error", "max_rate_tracking_error")
    doc = {
        "robot": biped.name,
        "method": "dgf",
        "plan": source,
        "feedback": spec.feedback,
        "gait": None if gait is None else {k: gait.summary()[k] for k in ("period", "step_length", "speed", "seconds")},
        "switch": res.switch,
        "status": tr.status,
        "reason": tr.reason,
        "steps": [{k: s[k] for k in keys + ("min_swing_height", "t_start_real", "t_end_real")} for s in res.steps],
        "plan_max_abs_u": np.max([s["plan_max_abs_u"] for s in res.steps], axis=0).tolist() if res.steps else None,
        "tracked_max_abs_u": np.max([s["tracked_max_abs_u"] for s in res.steps], axis=0).tolist() if res.steps else None,
        "max_tracking_error": max((s["max_tracking_error"] for s in res.steps), default=None),
        "max_rate_tracking_error": max((s["max_rate_tracking_error"] for s in res.steps), default=None),
        "precompute_s": res.gf.precompute_seconds,
        "on_demand_us_per_step": res.on_demand_us,
        "verify_error": res.verify_error,
        "integrations": res.gf.integrations,
    }
    from .metrics import step_metrics, summary

    doubts = []
    if tr.n_steps:  # the walk's own honesty numbers: friction, ZMP against the sole, swing foot, torques
        m = summary(step_metrics(biped, tr))
        doc["honesty"], doubts = _gait_honesty(biped, tr)
        if has_ankle_motor(biped):  # the ankle torque needs a foot this long
            doc["zmp_range"], doc["foot_length_needed"] = [m["zmp_min"], m["zmp_max"]], m["foot_length_needed"]
    if out is not None:
        tr.save(out)
    _show(args, [(biped, tr)], "pinbiped: DGF plan")
    for doubt in doubts:
        print(f"pinbiped: warning: the planned walk {doubt}", file=sys.stderr)
    if args.json:
        _print_json(doc)
    else:
        rows = [
            [
                i + 1,
                s["t0"],
                s["tf"],
                s["t_end_real"],
                " ".join(f"{v:.2f}" for v in s["plan_max_abs_u"]),
                " ".join(f"{v:.2f}" for v in s["tracked_max_abs_u"]),
                s["max_tracking_error"],
                s["max_rate_tracking_error"],
            ]
            for i, s in enumerate(res.steps)
        ]
        header = ["step", "t0 [s]", "tf [s]", "switch [s]", "plan max |u| [N m]", "tracked max |u| [N m]", "max err [rad]", "[rad/s]"]
        if gait is not None:
            g = gait.summary()
            print(
                f"plan: {len(res.steps)} steps of {biped.name}'s own powered gait (step {g['step_length']:.3f} m, "
                f"{g['period'] / gait.cycle:.3f} s; found in {g['seconds']:.1f} s), tracked by computed torque"
            )
        print(_table(rows, header))
        print(
            f"legs switched: {res.switch}; precompute {res.gf.precompute_seconds:.3f} s, on demand {res.on_demand_us:.0f} µs per step "
            "(100 samples, median of 50 warm calls), "
            "agreement with the Hamiltonian-exponential solution "
            + ("n/a (e^{Ht} is ill-conditioned over these steps)" if res.verify_error is None else f"{res.verify_error:.1e}")
            + f"; walk: {tr.status} ({tr.reason})"
        )
        if "honesty" in doc:
            h = doc["honesty"]
            print(f"friction ratio up to {h['friction_ratio_max']:.3g}, normal force down to {h['normal_force_min']:.3g} N")
        if "foot_length_needed" in doc:
            z0, z1 = doc["zmp_range"]
            print(f"ZMP {z0:.4f} .. {z1:.4f} m: the ankle torque needs a foot {doc['foot_length_needed']:.4f} m long")
    return 0 if tr.status == "ok" else 1


def cmd_sweep(args) -> int:
    from .sweep import load_results, load_sweep, run_sweep, summary

    spec = load_sweep(args.spec, max_points=args.max_points)
    if spec.factory is None and spec.controller != "passive":  # the CLI is the layer that knows controllers
        from dataclasses import replace

        spec = replace(spec, factory="pinbiped.controllers.registry:make_batch")
    out = args.out or str(Path(args.spec).with_suffix("")) + "_results"
    run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers, resume=args.resume, progress=not args.json)
    res = summary(load_results(out))
    if args.json:
        _print_json({"out": out, **res})
    else:
        print(f"{res['points']} points: {res['walked']} walked, {res['stable']} stable; results in {out}/")
    return 0


def cmd_plot(args) -> int:
    from .sweep import plot_results

    png = plot_results(args.result, _out_file(args.png, ".png", "--png"), args.x, args.y, args.contour)
    print(f"figure written to {png}")
    return 0


def cmd_urdf(args) -> int:
    """Write a parametric robot (URDF + TOML spec)."""
    from .parametric import write_robot

    params = {}
    extra = list(args.params)
    while extra:
        key = extra.pop(0)
        if not key.startswith("--") or not extra:
            raise PinbipedError(f"parameters are given as --name value pairs, got '{key}'")
        name, value = key[2:].replace("-", "_"), extra.pop(0)
        try:
            params[name] = int(value) if name == "N" else float(value)
        except ValueError:
            raise PinbipedError(f"parameter --{name} needs a number, got '{value}'") from None
    urdf, spec = write_robot(args.kind, args.output, force=args.force, **params)
    if args.json:
        _print_json({"urdf": str(urdf), "spec": str(spec), "params": params})
    else:
        print(f"wrote {urdf} and {spec}")
    return 0


def cmd_init(args) -> int:
    from .init_spec import write_spec

    out, messages, _ = write_spec(args.urdf, args.out, args.force)
    for m in messages:
        print(f"init: {m}", file=sys.stderr)
    target = args.urdf if out.resolve() == Path(args.urdf).resolve().with_suffix(".toml") else out
    print(f"starter spec written to {out}; check it, then: pinbiped check {target}")
    return 0


def cmd_check(args) -> int:
    """Load a robot and print its summary, or every problem found (each with its fix)."""
    from .diagnose import diagnose

    d = diagnose(args.robot)
    if args.json:
        _print_json(d.to_dict())
    else:
        for k, v in d.summary.items():
            if k != "joint_limits":
                print(f"{k:18s} {v}")
        if d.limits:
            print("joint limits [rad]:")
            for name, lim in d.limits.items():
                print(f"  {name:24s} {'unlimited' if lim is None else f'{lim[0]:g} .. {lim[1]:g}'}")
        for title, items in (("read from the URDF", d.notes), ("warnings", d.warnings), ("problems", d.problems)):
            if items:
                print(f"{title}:")
                for s in items:
                    print(f"  - {s}")
    if not d.ok:
        print(f"pinbiped: error: {args.robot}: {len(d.problems)} problem(s) (listed above, each with its fix)", file=sys.stderr)
        return 2
    return 0


def _check_out_folder(out: str) -> None:
    """``--out`` names a folder that exists or can be made (checked before a long run)."""
    p = Path(out)
    if p.exists() and not p.is_dir():
        raise PinbipedError(f"--out {out} is a file; --out names a folder (the figures, learned.npz and result.json go in it)")
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                raise PinbipedError(f"--out {out}: {parent} is a file, so no folder can be made under it")
            break


def cmd_learn(args) -> int:
    """Satoh & Fujimoto's iterative learning control: learn a periodic gait by trials."""
    from pinbiped.controllers.ilc import ILCLearner, ILCSettings, LearnStatus

    from .metrics import has_ankle_motor
    from .robot import Biped

    if args.every < 1:
        raise PinbipedError(f"--every must be a positive number of iterations, got {args.every}")
    if args.out:
        _check_out_folder(args.out)
        if not args.checkpoint:  # a run with an output folder keeps its learner there: nothing lost to a Ctrl-C
            Path(args.out).mkdir(parents=True, exist_ok=True)
            args.checkpoint = str(Path(args.out) / "checkpoint.npz")
    if args.resume and not args.checkpoint:
        raise PinbipedError("--resume needs --checkpoint FILE (or --out DIR, whose checkpoint.npz it continues)")
    if args.checkpoint:  # checked before the run, so that its result cannot be lost at the end
        from pinbiped.controllers.ilc_checkpoint import check_writable

        check_writable(args.checkpoint)
    biped = Biped.from_urdf(args.robot)
    if args.ankle_torque and not has_ankle_motor(biped):
        from dataclasses import replace

        biped = Biped.from_urdf(args.robot, spec=replace(biped.spec, ankle_actuated=True))
    over = {}
    if args.law is not None:
        over["law"] = args.law
    if args.optimizer is not None:
        over["optimizer"] = args.optimizer
    if args.t1 is not None:
        over["t1"] = args.t1
    start_note = None
    if not args.paper and biped.name != "kneed_torso" and _at_rest(biped.spec.x0):
        x0, start_note = _learning_start(args, biped)
        if x0 is not None:  # a user's robot from its gait: the learner also keeps friction, the ZMP and the torque limits
            over["x0"], over["limits"] = x0, True
    settings = ILCSettings.paper(**over) if args.paper else ILCSettings.default(biped, **over)
    learner = ILCLearner.resume(biped, settings, args.checkpoint) if args.resume else ILCLearner(biped, settings)
    res = learner.run(args.iterations, checkpoint=args.checkpoint, every=args.every, progress=not args.json)
    if res.status == "interrupted":
        kept = f"checkpoint {args.checkpoint} kept (continue with --resume)" if args.checkpoint else "no --checkpoint: nothing kept"
        return interrupted(f"after {res.iterations} iterations; {kept}")
    learned = learner.plant.trajectory(res.best, 4)  # applied torques and touchdown events
    shown = bool(np.all(np.isfinite(learned.q)) and np.all(np.isfinite(learned.v)))  # not a trial that blew up
    doc = {"robot": biped.name, "method": "ilc", "optimizer": settings.optimizer, "law": settings.law, "t1": settings.t1, **res.summary()}
    doc["start"] = start_note or "the spec's [initial] x0"
    doc["settings"] = json.loads(settings.to_json())
    doubts = []
    if shown and learned.n_steps:  # what the learned walk itself shows, and whether the robot could walk it
        doc["honesty"], doubts = _gait_honesty(biped, learned)
    if args.out:
        from .viz.plots import series, stick_diagrams

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        it = np.arange(len(res.cost_history))
        doc["figures"] = [
            str(series(it, {"cost": res.cost_history}, out / "cost.png", "iteration", "Γ", f"{biped.name}: cost (Fig. 4)", logy=True)),
            str(
                series(
                    it,
                    {"error": res.estimation_error_history},
                    out / "estimation_error.png",
                    "iteration",
                    "|ỹd⁻ - ẏd⁻| [rad/s]",
                    f"{biped.name}: impact-map estimate (Fig. 5)",
                    logy=True,
                )
            ),
        ]
        walks = (("before learning", learner.plant.trajectory(res.first)), ("after learning", learner.plant.trajectory(res.best)))
        panels = [
            (label, biped, walk)
            for label, walk in walks
            if np.all(np.isfinite(walk.q)) and np.all(np.isfinite(walk.v))  # a trial that blew up has no stick figure
        ]
        if panels:
            doc["figures"].append(str(stick_diagrams(panels, out / "stick.png", f"{biped.name}: initial and terminal times (Fig. 6)")))
        if shown:
            learned.save(out / "learned.npz")
        (out / "result.json").write_text(json.dumps(_finite(doc), default=float, allow_nan=False))
    if shown:
        _show(args, [(biped, learned)], "pinbiped: learned gait (ILC)")
    elif args.out or args.html or args.serve:
        print(f"pinbiped: warning: the best trial blew up ({res.status}); no learned.npz and no viewer", file=sys.stderr)
    for doubt in doubts:
        print(f"pinbiped: warning: the learned gait {doubt}", file=sys.stderr)
    if args.json:
        _print_json(doc)
    else:
        m = res.metrics
        line = f"{res.status}: {res.iterations} iterations, {res.trials} trials"
        line += f" (walking gait at trial {res.trials_to_gait})" if res.trials_to_gait is not None else ""
        line += f", {res.seconds:.1f} s"
        if res.cost_history:
            line += f"; cost {res.cost_history[0]:.4g} -> {res.cost_history[-1]:.4g} (monotone: {doc['cost_monotone']})"
        if m.get("terminal_periodicity_error") is not None and "step_length" in m:  # not for a trial that blew up
            line += (
                f"; periodicity error {m['terminal_periodicity_error']:.3g}, "
                f"toe at mid-step {m['min_toe_clearance_mid']:.3f} m (h_d {m['h_d']}), step {m['step_length']:.3f} m"
            )
        print(line + (f"; {res.reason}" if res.reason else ""))
    return 0 if res.status in (LearnStatus.DONE, LearnStatus.CONVERGED) else 1


def _at_rest(x0) -> bool:
    """Whether a spec's start state is no gait's: none, or a posture at rest (``init``'s standing
    start for a robot with no passive gait): a learner from there learns to step in place."""
    if x0 is None:
        return True
    x0 = np.asarray(x0, dtype=float)
    return not np.any(x0[x0.size // 2 :])


def _learning_start(args, biped) -> tuple[tuple[float, ...] | None, str]:
    """The ILC learner's start for a robot whose spec starts at rest: the post-impact state of its
    powered gait (``gait_opt.find_powered_gait``), a step of the size it walks (from rest, TALOS's
    learner converged to stepping in place). On --resume, the start the checkpoint's run used.
    (x0 or None to keep the spec's, a note saying which)."""
    from pinbiped.controllers.gait_opt import find_powered_gait

    if args.resume and Path(args.checkpoint).is_file():
        from .input_files import read_npz

        try:
            x0 = json.loads(str(read_npz(args.checkpoint, "checkpoint", "ILC checkpoint")["settings"]))["x0"]
        except (KeyError, TypeError, ValueError):
            x0 = None  # not this learner's checkpoint: resume says so
        return (None if x0 is None else tuple(x0)), "the start the checkpoint's run used"
    with _progress(None, "iteration", args.json, "searching a start: the robot's powered gait") as bar:
        try:
            gait = find_powered_gait(biped, progress=bar)
        except PinbipedError as exc:
            print(f"pinbiped: warning: no powered gait to start from ({exc}); the learner starts at rest", file=sys.stderr)
            return None, "the spec's start, at rest (no powered gait found)"
    note = f"the post-impact state of its powered gait (step {gait.step_length:.3f} m): the spec's start is at rest"
    if not args.json:
        print(f"pinbiped: the learner starts from {note}", file=sys.stderr)
    return tuple(float(v) for v in gait.x0), note


def _gait_honesty(biped, traj) -> tuple[dict, list[str]]:
    """A learned or planned walk's honesty numbers (``walk.honesty``: friction, ZMP, swing foot,
    torques) and what in them says the robot could not walk it: a friction ratio over 1, a
    negative normal force, an ankle torque
    needing a foot longer than the sole (a point foot: than half the leg), no forward step, a
    torque over its joint's effort limit."""
    from pinbiped.controllers.gait_opt import leg_length

    from .metrics import step_metrics, summary
    from .walk import honesty

    m = summary(step_metrics(biped, traj))
    h = {**honesty(biped, traj, m), "step_length": m["step_length"]}
    doubts = []
    if h["friction_ratio_max"] > 1.0:
        doubts.append(f"needs a friction ratio of {h['friction_ratio_max']:.3g} (over 1: the stance foot would slip)")
    need, sole = h["foot_length_needed"], h["sole"]
    room = sole[1] - sole[0] if sole else 0.5 * leg_length(biped)
    if need is not None and need > room + 1e-9:
        doubts.append(f"needs a foot {need:.3g} m long for its ankle torque ({'the sole is' if sole else 'half the leg is'} {room:.3g} m)")
    if h["normal_force_min"] < 0.0:
        doubts.append(f"pulls on the ground (normal force down to {h['normal_force_min']:.3g} N: the stance foot would lift)")
    if not m["step_length"] > 0.01:
        doubts.append(f"does not step forward (mean step {m['step_length']:.3g} m)")
    over = {j: (tau, h["effort_limit"][j]) for j, tau in h["peak_torque"].items() if tau > h["effort_limit"].get(j, math.inf)}
    if over:
        doubts.append("exceeds the URDF's effort limits: " + ", ".join(f"{j} {tau:.3g} of {lim:.3g} N m" for j, (tau, lim) in over.items()))
    return h, doubts


def _powered(biped, *, slope, speed, progress, checkpoint):
    """A powered gait by optimisation (``pinbiped.controllers.gait_opt``), as ``walk`` asks for it."""
    from pinbiped.controllers.gait_opt import find_powered_gait

    gait = find_powered_gait(biped, slope=slope, speed=speed, progress=progress, checkpoint=checkpoint)
    return "optimised", gait.controller(biped), gait.x0, gait.contact, gait.cycle


def _virtual_gravity(biped, phi):
    """Asano & Luo's virtual gravity in its general form (``pinbiped.controllers.virtual_gravity``)."""
    from pinbiped.controllers.virtual_gravity import VirtualGravity

    return VirtualGravity(biped, phi)


def cmd_walk(args) -> int:
    """From a URDF to a gait walked in the simulator: passive limit cycle, else a powered gait."""
    from .validate import output_folder
    from .viz.scene import gait_scene, recording_visualizer, write_html
    from .walk import NoGait, check_request, walk

    check_request(args.steps, args.slope, args.speed)  # before any work
    out = output_folder(args.out or f"{Path(args.robot).stem}_walk", "--out")
    checkpoint = out / "search.npz"  # a powered search keeps its best iterate here
    if args.resume and not checkpoint.exists():
        raise PinbipedError(f"--resume: no search to resume ({checkpoint} not found)")
    if not args.resume and checkpoint.exists():
        checkpoint.unlink()  # a fresh search
    try:
        with _progress(None, "try", args.json, "searching a gait") as search, _progress(args.steps, "step", args.json) as bar:
            w = walk(
                args.robot,
                slope=args.slope,
                speed=args.speed,
                steps=args.steps,
                powered=_powered,
                virtual=_virtual_gravity,
                progress=bar,
                search_progress=search,
                out=out,
            )
    except NoGait as exc:
        if args.json:
            _print_json({"robot": args.robot, "kind": None, "status": "no_gait", "reason": str(exc), "steps": 0})
        print(f"pinbiped: {exc}", file=sys.stderr)
        return 1
    try:
        out.mkdir(exist_ok=True)
    except OSError as exc:
        raise PinbipedError(f"cannot make --out folder {out}: {exc.strerror}") from None
    npz = w.trajectory.save(out / "walk.npz")
    vis = recording_visualizer()
    info = gait_scene(vis, [(w.biped, w.trajectory)], camera="follow")
    for line in filter(None, info["mesh_notes"]):
        print(line, file=sys.stderr)
    html = write_html(vis, out / "walk.html", f"{w.biped.name}: {w.kind} gait")
    doc = {**w.summary(), "walk": str(npz), "html": str(html)}
    if args.json:
        _print_json(doc)
    else:
        for n in w.notes:
            print(f"walk: {n}", file=sys.stderr)
        h = w.honesty
        print(f"{w.biped.name}: {w.kind} gait on slope {w.slope:g} rad, {w.steps} steps ({w.status})")
        rows = [
            ["period [s]", w.period],
            ["step length [m]", w.step_length],
            ["speed [m/s]", w.speed],
            ["max |multiplier|", doc["max_abs_multiplier"] if doc["max_abs_multiplier"] is not None else "-"],
            ["friction ratio max", h["friction_ratio_max"]],
            ["normal force min [N]", h["normal_force_min"]],
            ["lowest swing foot [m]", h["min_swing_height"]],
        ]
        if h["zmp_range"] is not None:
            sole = f" (sole {h['sole'][0]:+.3f} .. {h['sole'][1]:+.3f})" if h["sole"] else " (point foot)"
            rows.append(["ZMP range [m]", f"{h['zmp_range'][0]:+.4f} .. {h['zmp_range'][1]:+.4f}{sole}"])
            rows.append(["foot length needed [m]", h["foot_length_needed"]])
        for name, tau in h["peak_torque"].items():
            lim = h["effort_limit"].get(name)
            rows.append([f"peak torque {name} [N m]", f"{tau:.4g}" + (f" of {lim:g}" if lim else " (no limit given)")])
        print(_table(rows, ["quantity", "value"]))
        print("multipliers: " + (", ".join(f"{complex(*z):.4g}" for z in doc["multipliers"]) or "-"))
        print(f"walk written to {npz}; viewer page {html}")
    return 0 if w.status == "ok" else 1


def cmd_demo(args) -> int:
    """Asano & Luo's VPDW gait on the bundled compass (Table I): numbers, figures, viewer page."""

    from pinbiped.controllers.vpdw import VPDW, VPDWParams

    from .controller import start_state
    from .poincare import find_fixed_point
    from .robot import Biped
    from .simulate import simulate
    from .validate import output_folder, steps
    from .viz.plots import phase_portrait, time_histories

    n_steps = steps(args.steps, "--steps")
    out = output_folder(args.out, "--out")  # checked before the work, made after it
    biped = Biped.from_urdf("compass", slope=0.0)
    ctrl = VPDW(biped, VPDWParams())
    eq = ctrl.eq[0]
    print("Asano & Luo (2009): virtual passive dynamic walking of the compass biped on level ground,")
    print("θ_H* = 0.40 rad, T_set = 0.70 s, virtual slope φ = 0.02 rad, kp = 2500, kd = 100 (Table I)")
    c0, x0 = start_state(biped, ctrl)
    tr = simulate(biped, ctrl, x0, contact=c0, steps=n_steps, options=SimOptions(max_step=5e-3, rtol=1e-10, atol=1e-10))
    fp = find_fixed_point(biped, ctrl, x0, contact=c0, options=SimOptions(rtol=1e-10, atol=1e-10, record=False))
    rep = analysis_report(biped, fp)
    rows = [
        ["restored energy ΔE (Eq. 33) [J]", "-", eq.delta_e],
        ["θ̇1- at impact, Eq. 19 [rad/s]", "-", eq.theta_dot_star],
        ["θ̇1- at impact, simulated [rad/s]", "= Eq. 19", float(fp.trajectory.events[-1].x_pre[2])],
        ["energy-loss coefficient ε (Eq. 27)", "-", eq.epsilon],
        ["largest Floquet multiplier", "ε (rimless-wheel principle)", rep["max_abs_multiplier"]],
        ["step period [s]", "≥ T_set", rep["period"]],
        ["walking speed [m/s]", "-", rep["speed"]],
        ["specific resistance", "0.0333", rep["specific_resistance"]],
        ["ZMP min [m]", "≥ -0.10", rep["zmp_range"][0]],
        ["ZMP max [m]", "≤ 0.04", rep["zmp_range"][1]],
    ]
    print(_table(rows, ["quantity", "paper", "pinbiped"]))
    print(f"walk: {tr.n_steps} steps, status {tr.status}")
    try:
        out.mkdir(exist_ok=True)
    except OSError as exc:
        raise PinbipedError(f"cannot make --out folder {out}: {exc.strerror}") from None
    for png in (phase_portrait(biped, tr, out / "demo_phase_portrait.png"), time_histories(biped, tr, out / "demo_time_histories.png")):
        print(f"figure written to {png}")
    print("all of the paper's figures: python examples/compass_vpdw.py")
    _show(args, [(biped, tr)], "pinbiped demo: Asano-Luo VPDW")
    return 0 if tr.status == "ok" else 1


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors on one line (``pinbiped: error: ...``, exit 2), as every other error."""

    def error(self, message: str):
        command = self.prog.removeprefix("pinbiped").strip()
        self.exit(2, f"pinbiped: error: {command + ': ' if command else ''}{PinbipedError(message)}\n")


def _over(text: str) -> tuple[str, float, float]:
    """--over NAME=A:B: the parameter (slope, robot.NAME of a parametric robot or controller.NAME of
    --controller) and its range."""
    name, sep, rng = text.partition("=")
    lo, sep2, hi = rng.partition(":")
    name = name.strip()
    if not sep or not sep2:
        raise PinbipedError(f"--over must be NAME=A:B (e.g. slope=0.0:0.09, robot.mH=5:20 or controller.phi=0.01:0.05), got '{text}'")
    kinds = ("robot.", "controller.", "spec.")
    if name != "slope" and not any(name.startswith(k) and len(name) > len(k) for k in kinds):
        raise PinbipedError(
            f"--over {name!r}: continue over slope=A:B [rad], robot.NAME=A:B (a parametric robot's parameter), "
            "controller.NAME=A:B (a parameter of --controller) or spec.NAME=A:B (an entry of the spec's [params])"
        )
    from . import validate

    bounds = (-1.5, 1.5) if name == "slope" else (None, None)
    a = validate.number(f"--over {name} start", _float(lo), *bounds)
    b = validate.number(f"--over {name} end", _float(hi), *bounds)
    if a == b:
        raise PinbipedError(f"--over {name}={lo}:{hi}: the range is empty")
    return name, a, b


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise PinbipedError(f"not a number: '{text}'") from None


BRUTE_CHAIN = 25  # values per chain of the brute-force diagram (a chain starts from the followed gait)


def cmd_continue(args) -> int:
    """Follow the robot's passive gait over the slope or a parametric robot's parameter: branches,
    bifurcations, the cascade."""
    from . import continuation as cont
    from . import validate

    name, p0, p1 = _over(args.over)
    args.depth = validate.integer("--depth (period doublings to follow)", args.depth, 0, cont.MAX_DEPTH)
    args.cycle = validate.integer("--cycle (steps per period)", args.cycle, 1, validate.MAX_CYCLE)
    args.brute = validate.integer("--brute (parameter values of the brute-force diagram)", args.brute, 0, 10_000)
    args.brute_steps = validate.integer("--brute-steps", args.brute_steps, 2, 100_000)
    if args.resume and not args.out:
        raise PinbipedError("--resume needs --out DIR (the folder whose journal.jsonl it continues)")
    out = validate.output_folder(args.out, "--out") if args.out else None
    png = _out_file(args.png, ".png", "--png") if args.png else None
    args.controller_params = controller_params(args)
    args.workers = validate.integer("--workers", args.workers, 1, 1024) if args.workers is not None else None
    if args.scheduler is not None:
        from .workers import check_scheduler

        check_scheduler(args.scheduler)
    from pinbiped.controllers.families import NamedFamily

    family = NamedFamily(args.robot, name, args.controller, args.controller_params, args.slope)
    family(p0)  # a bad robot, parameter name or value: one line now, not after the start's search
    return _continue(args, family, name, p0, p1, out, png)


def _gait_walk(family, point, contact: int):
    """(biped, trajectory): the gait of a continuation point (a ``continuation.Point`` or a row of
    points.parquet) walked two of its periods, at least 4 steps, for viewing."""
    from .simulate import simulate

    if isinstance(point, dict):
        param, cycle = float(point["param"]), int(point["cycle"])
        x = np.array([point[f"x{i}"] for i in range(sum(k.startswith("x") and k[1:].isdigit() for k in point))])
    else:
        param, cycle, x = point.param, point.cycle, point.x
    biped, ctrl = family(param)
    return biped, simulate(biped, ctrl, x, contact=contact, steps=max(4, 2 * cycle), options=SimOptions(max_step=0.02))


def _points_walk(path: str, index: int, families: list):
    """The gait of row ``index`` of a continuation's points.parquet (``continue --out DIR``), on
    the family its diagram.json beside it records."""
    from .input_files import read_bytes

    folder = Path(path).parent
    try:
        doc = json.loads(read_bytes(folder / "diagram.json", "continuation diagram", "continue --out's diagram.json").decode())
        family_keys = [doc[k] for k in ("robot_arg", "over", "controller", "params", "slope", "contact")]
    except (ValueError, KeyError, TypeError) as exc:
        raise PinbipedError(f"{folder / 'diagram.json'}: not a continuation's diagram ({type(exc).__name__}: {exc})") from None
    import pyarrow.parquet as pq

    try:
        rows = pq.read_table(path).to_pylist()
    except Exception as exc:  # pyarrow's errors have no common base
        raise PinbipedError(f"{path}: not a continuation's points.parquet ({type(exc).__name__})") from None
    if not 0 <= index < len(rows):
        raise PinbipedError(f"--point {index}: {path} has rows 0..{len(rows) - 1}")
    from pinbiped.controllers.families import NamedFamily

    robot, over, controller, params, slope, contact = family_keys
    family = NamedFamily(robot, over, controller, params, slope)
    families.append(family)
    biped, _ = family(float(rows[index]["param"]))
    return _gait_walk(family, rows[index], biped.contact_index(contact))


def _continue_start(args, biped, ctrl, what: str):
    """The gait a continuation starts from: Newton from --x0 (on --contact), else from the
    controller's or the spec's start; when that fails for a passive period-one gait, the guesses
    init walks (``passive_gait.guesses``: the first stable gait they lead to)."""
    from . import validate
    from .controller import start_state
    from .gait_search import search_gait
    from .passive_gait import guesses
    from .poincare import find_fixed_point

    c0, x_start = start_state(biped, ctrl)
    if args.contact is not None:
        c0 = biped.contact_index(args.contact)
    if args.x0 is not None:
        x_start = validate.state(biped, args.x0, "--x0")
    try:
        return find_fixed_point(biped, ctrl, x_start, contact=c0, cycle=args.cycle)
    except PinbipedError as exc:
        if ctrl is not None or args.x0 is not None or args.cycle != 1:
            raise PinbipedError(f"no {what} to start from ({exc})") from None
        try:
            return search_gait(biped, None, guesses(biped, c0), c0)
        except PinbipedError as exc2:
            raise PinbipedError(f"no {what} to start from: Newton from the spec's start: {exc}; from init's guesses: {exc2}") from None


def _continue(args, family, name: str, p0: float, p1: float, out, png) -> int:
    """``continue``'s work, its options checked (``cmd_continue``)."""
    from . import continuation as cont
    from .atomic import write_all_atomically

    biped, ctrl = family(p0)
    kind = "passive" if ctrl is None else args.controller
    # over the slope, a range holding the spec's slope starts there (its start state is a gait) and
    # goes both ways: slope=0.0:0.09 has no gait at 0
    ps = biped.spec.slope if name == "slope" and min(p0, p1) < biped.spec.slope < max(p0, p1) else p0
    if ps != p0:
        biped, ctrl = family(ps)
    fp = _continue_start(args, biped, ctrl, f"{kind} gait of {biped.name} at {name} = {ps:g}")
    c0 = fp.contact
    journal = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        keys = ("robot", "over", "slope", "cycle", "depth", "brute", "brute_steps", "controller", "x0", "contact")
        header = {k: getattr(args, k) for k in keys}
        header["params"] = args.controller_params
        journal = cont.Journal(out / "journal.jsonl", header, resume=args.resume)
    import contextlib

    from .workers import dask_client

    stack = contextlib.ExitStack()
    try:
        client = None if not (args.scheduler and args.brute) else stack.enter_context(dask_client(args.scheduler, args.workers))
        with _progress(None, "pt", args.json, desc="continuation") as bar:
            back = p0 if ps != p0 else None
            dia = cont.diagram(
                family, fp.x, ps, p1, contact=c0, cycle=args.cycle, depth=args.depth, progress=bar, journal=journal, back_to=back
            )
        brute = None
        if args.brute:
            with _progress(args.brute, "value", args.json, desc="brute force") as bar:
                keep = min(64, args.brute_steps // 2)
                values = np.linspace(p0, p1, args.brute)
                first = [q for br in dia.branches if br.cycle == args.cycle for q in br.points]

                def nearest(p, first=first):  # a value where the walk fell: start again from the followed gait nearest it
                    return min(first, key=lambda q: abs(q.param - p)).x

                brute = cont.brute_force(
                    family,
                    nearest(values[0]),
                    values,
                    contact=c0,
                    steps=args.brute_steps,
                    keep=keep,
                    progress=bar,
                    journal=journal,
                    restart=nearest,
                    chunk=BRUTE_CHAIN,
                    workers=args.workers or os.cpu_count() or 1,
                    client=client,
                )
        rows = cont.gait_rows(dia, family, contact=c0)  # each point's orbit walked: seconds, still the journal's work
    except KeyboardInterrupt:
        if journal is None:
            raise
        return interrupted(f"journal {journal.path} kept (continue with --resume)")
    finally:
        stack.close()
    bifs = [
        {"kind": b.kind, "branch": b.branch, "cycle": b.cycle, "param": b.param, "critical": [b.critical.real, b.critical.imag]}
        for br in dia.branches
        for b in br.bifurcations
    ]
    doc = {
        "robot": biped.name,
        "robot_arg": args.robot,  # as given: ``view DIR/points.parquet`` rebuilds the family from it
        "controller": args.controller,
        "params": args.controller_params,
        "over": name,
        "slope": args.slope,
        "contact": biped.contacts[c0].name,
        "range": [p0, p1],
        "start": ps,
        "branches": [
            {"index": br.index, "cycle": br.cycle, "points": len(br.points), "from": br.points[0].param, "to": br.points[-1].param}
            | {"ended": br.ended}
            for br in dia.branches
        ],
        "bifurcations": bifs,
        "cascade": dia.cascade,
        "brute_force_onset": cont.chaos_onset(brute) if brute is not None else None,
    }
    files = []
    if out is not None:
        import pyarrow as pa

        from .sweep_store import parquet_bytes

        items = [(out / "points.parquet", lambda f: f.write(parquet_bytes(pa.Table.from_pylist(rows))))]
        items.append((out / "diagram.json", lambda f: f.write(json.dumps(_finite(doc), indent=1).encode())))
        if brute is not None:
            cols = ["param", "step_period"] + [f"x{i}" for i in range(brute.shape[1] - 2)]
            table = pa.table({c: brute[:, i] for i, c in enumerate(cols)}) if len(brute) else pa.table({c: [] for c in cols})
            items.append((out / "brute.parquet", lambda f, table=table: f.write(parquet_bytes(table))))
        files += [str(p) for p in write_all_atomically(items)]
    if png is not None:
        from .viz.plots import bifurcation_diagram

        label = "slope [rad]" if name == "slope" else f"{name} (slope {biped.slope:g} rad)"
        files.append(str(bifurcation_diagram(rows, png, brute, f"{biped.name}: {kind} gaits over {name}", label)))
    if args.html or args.serve:  # the gait at the middle of each branch, walked two periods
        walks = [_gait_walk(family, br.points[len(br.points) // 2], c0) for br in dia.branches]
        _show(args, walks, f"{biped.name}: one gait per branch over {name}")
        if args.html:
            files.append(str(Path(args.html)))
    doc["files"] = files
    if args.json:
        _print_json(doc)
        return 0
    print(f"{biped.name}: gaits over {name} {p0:g}..{p1:g}")
    table = [[b["kind"], b["cycle"], b["param"], b["critical"][0]] for b in bifs]
    print(_table(table, ["bifurcation", "period", name, "multiplier"]))
    casc = dia.cascade
    if casc.get("ratios"):
        print(f"Feigenbaum ratios {', '.join(f'{r:.4g}' for r in casc['ratios'])} (the limit: 4.669)")
    if "onset_estimate" in casc:
        print(f"onset of chaos estimated from the cascade: {name} {casc['onset_estimate']:.6g}")
    if doc["brute_force_onset"] is not None:
        print(f"onset in the brute-force diagram (16 or more distinct step durations): {name} {doc['brute_force_onset']:.6g}")
    for f in files:
        print(f"written: {f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pinbiped", description="Biped walking gaits on Pinocchio.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("robots", help="list the robots pinbiped can load by name")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_robots)

    p = sub.add_parser("controllers", help="list the controllers --controller and sweeps can use")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_controllers)

    p = sub.add_parser("simulate", help="simulate a walk and print one line per step")
    _simulate_args(p)
    _controller_args(p)
    p.add_argument("--steps", type=_count, default=10, help="number of steps, 1..100000 (default 10)")
    p.add_argument("--t-max", type=float, default=math.inf, help="stop at this time [s] (> 0)")
    p.add_argument("--out", default=None, help="write the trajectory to FILE.npz")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _view_args(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("analyze", help="find the periodic gait (fixed point), its stability and energetics")
    _simulate_args(p, rtol=1e-10)
    _controller_args(p)
    p.add_argument("--cycle", type=_count, default=1, help="steps per period, 1..16 (2 for an asymmetric biped)")
    p.add_argument("--mu", type=float, default=None, help="friction coefficient: report steps whose stance foot would slip")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _view_args(p)
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("continue", help="follow a gait over the slope or a parameter: folds, period doublings, the cascade to chaos")
    p.add_argument("robot", help="bundled robot name or a .urdf path with its .toml spec beside it")
    p.add_argument(
        "--over",
        required=True,
        metavar="NAME=A:B",
        help="the parameter and its range: slope=0.0:0.09 [rad]; robot.NAME=A:B for a parametric robot (compass, kneed-torso, "
        "rimless-wheel: e.g. robot.mH=5:20 [kg]); controller.NAME=A:B for a parameter of --controller (e.g. "
        "controller.phi=0.01:0.05); spec.NAME=A:B for an entry of the spec's [params] (read by controllers)",
    )
    p.add_argument(
        "--slope",
        type=float,
        default=None,
        help="the fixed slope [rad] for --over robot.NAME, controller.NAME or spec.NAME (default: the spec's)",
    )
    p.add_argument("--cycle", type=int, default=1, help="steps per period of the starting gait (default 1)")
    p.add_argument("--x0", type=_floats, default=None, help="a guess of the starting gait (paper coordinates, comma-separated)")
    p.add_argument("--contact", default=None, help="its stance contact frame (default: the spec's)")
    p.add_argument("--depth", type=int, default=0, help="period doublings to follow from the first flip, 0..6 (default 0)")
    p.add_argument("--brute", type=int, default=0, metavar="N", help="also the brute-force diagram at N slopes (default 0: none)")
    p.add_argument("--brute-steps", type=int, default=300, help="steps simulated per slope of the brute-force diagram (default 300)")
    p.add_argument(
        "--workers", type=int, default=None, help=f"processes for the brute force's chains of {BRUTE_CHAIN} values (default: all cores)"
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="run the brute force's chains on this Dask scheduler ('local-dask': a local cluster)",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="write points.parquet, diagram.json (and brute.parquet) here, and journal.jsonl of the work",
    )
    p.add_argument("--resume", action="store_true", help="go on with the work recorded in --out DIR's journal.jsonl")
    _view_args(p)
    p.add_argument("--png", default=None, metavar="FILE", help="write the bifurcation diagram as a PNG")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _controller_args(p)
    p.set_defaults(func=cmd_continue)

    p = sub.add_parser("view", help="show saved trajectories (.npz), or a continuation's gait, in the browser")
    p.add_argument("trajectories", nargs="+", help="trajectory files written by --out, or continue --out's DIR/points.parquet")
    p.add_argument("--robot", default=None, help="robot name or URDF (default: the one recorded in the file)")
    p.add_argument("--point", type=int, default=0, help="the row of a points.parquet whose gait to walk and show (default 0)")
    _view_args(p)
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("metrics", help="per-step gait metrics of a saved walk (.npz from simulate, plan or learn ilc)")
    p.add_argument("trajectory", metavar="FILE", help="a walk written by simulate/plan --out or learn ilc --out (learned.npz)")
    p.add_argument("--robot", default=None, help="robot name or URDF (default: the one recorded in the file)")
    p.add_argument("--mu", type=float, default=None, help="friction coefficient: report steps whose stance foot would slip")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_metrics)

    p = sub.add_parser("plan", help="plan optimal steps and track them on the nonlinear robot")
    p.add_argument("method", choices=["dgf"], help="dgf: Hao, Fujimoto & Hayakawa's double generating function method")
    p.add_argument("robot", help="bundled robot name or a .urdf path")
    p.add_argument(
        "--plan",
        default=None,
        metavar="FILE.toml",
        help="the plan (default: for a compass the paper's seven steps, Eqs. 38-41; for any other robot --steps steps of "
        "its own powered gait, tracked by computed torque)",
    )
    p.add_argument("--steps", type=int, default=None, help="steps of the default plan from the robot's own gait (default 10)")
    p.add_argument("--save-plan", default=None, metavar="FILE.toml", help="write the plan used as TOML (to edit and give to --plan)")
    p.add_argument("--ankle-torque", action="store_true", help="add a torque at a point foot (the papers' flat foot)")
    p.add_argument("--slope", type=float, default=None, help="ground slope [rad] (default 0: level)")
    p.add_argument(
        "--switch",
        choices=["guard", "planned"],
        default="guard",
        help="guard: touchdown where the swing foot reaches the ground (default); planned: legs switched at the planned "
        "times with the swing foot lifted, as the paper ignores contact",
    )
    p.add_argument("--out", default=None, help="write the tracked walk to FILE.npz")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _view_args(p)
    p.set_defaults(func=cmd_plan)

    from .sweep_spec import MAX_POINTS
    from .sweep_store import NUMERIC

    p = sub.add_parser("sweep", help="run a parameter sweep (grid or random) on local processes or a Dask cluster")
    p.add_argument("spec", help="sweep spec (TOML), see pinbiped.sweep")
    p.add_argument("--out", default=None, help="result folder (default: SPEC_results)")
    p.add_argument("--scheduler", default=None, help="local-dask, or tcp://HOST:PORT of a Dask scheduler (default: local processes)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--resume", action="store_true", help="skip the chunks already in the result folder (invalid parts are redone)")
    p.add_argument("--max-points", type=int, default=MAX_POINTS, help=f"refuse larger sweeps (default {MAX_POINTS})")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("plot", help="draw a sweep result as a map (PNG)")
    p.add_argument("result", help="a sweep result folder")
    p.add_argument("--png", default=None, help="output file (default: RESULT/_sweep.png)")
    p.add_argument("--x", default=None, help="axis on x (default: the first varying one)")
    p.add_argument("--y", default=None, help="axis on y (default: the second varying one)")
    p.add_argument("--contour", default="period", help=f"quantity drawn as contours: {', '.join(NUMERIC)} (default period)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("urdf", help="write a parametric robot: URDF and TOML spec")
    p.add_argument("kind", choices=["compass", "kneed-torso", "rimless-wheel"], help="robot family")
    p.add_argument("-o", "--output", required=True, help="output .urdf path (the .toml spec goes beside it; the folder must exist)")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.epilog = (
        "parameters as --name value: compass m mH l a (and m_right l_right a_right for an asymmetric biped); "
        "kneed-torso mB mF mT lB aB lF lT aF aT; rimless-wheel M l N"
    )
    p.set_defaults(func=cmd_urdf, params=[])

    p = sub.add_parser("init", help="write a starter TOML spec for a URDF (contacts, mirror pairs, reduction guessed)")
    p.add_argument("urdf", help="the robot's URDF")
    p.add_argument("--out", default=None, help="spec path, or a folder for URDF_STEM.toml (default: beside the URDF, same stem)")
    p.add_argument("--force", action="store_true", help="overwrite an existing spec")
    p.set_defaults(func=cmd_init)

    p = sub.add_parser("walk", help="find a gait for a robot (passive limit cycle, else powered) and walk it: DIR/walk.npz, DIR/walk.html")
    p.add_argument("robot", help="bundled robot name or a .urdf path (its spec is written by init when none stands beside it)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default: ROBOT_walk)")
    p.add_argument(
        "--slope", type=float, default=None, help="ground slope [rad] (default: scan 0.01..0.1 for a passive gait, level when powered)"
    )
    p.add_argument("--speed", type=float, default=None, help="walking speed [m/s] of a powered gait (default: the optimiser's)")
    p.add_argument("--steps", type=_count, default=20, help="steps to walk, 10..100000 (default 20)")
    p.add_argument("--resume", action="store_true", help="continue a powered search from DIR/search.npz")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_walk)

    p = sub.add_parser("check", help="load a robot, validate it and print its summary")
    p.add_argument("robot", help="bundled robot name or a .urdf path with its .toml spec beside it")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("learn", help="learn a gait by trials (Satoh & Fujimoto's ILC)")
    lsub = p.add_subparsers(dest="method", required=True, metavar="METHOD")
    p = lsub.add_parser("ilc", help="iterative learning control with variational symmetry and RLS impact estimation")
    p.add_argument("robot", help="bundled robot name or URDF path (needs every joint actuated)")
    p.add_argument(
        "--iterations",
        type=_updates,
        default=5000,
        help="update budget (default 5000, the paper's; broyden and lm stop at the first walking gait)",
    )
    p.add_argument(
        "--optimizer",
        choices=["broyden", "lm", "terminal", "lbfgs", "steepest"],
        default=None,
        help="broyden: measured periodicity, damped Gauss-Newton with the Jacobian estimated from the trials run "
        "(Broyden and adjoint Broyden updates; default); lm: the same with forward-difference probes every iteration; "
        "terminal: the paper's cost on Eq. 32's estimated reference plus the terminal state, its adjoint by variational "
        "symmetry (ψ perturbed in its initial state) and a Gauss-Newton step in the adjoints' span; "
        "lbfgs, steepest: the adjoint laws on Eq. 32's estimated reference (--paper: steepest)",
    )
    p.add_argument(
        "--law",
        choices=["2step", "3step"],
        default=None,
        help="adjoint iteration law for lbfgs/steepest (default 3step; --paper: 2step, §5's)",
    )
    p.add_argument("--t1", type=float, default=None, help="step time [s] (default 0.8)")
    p.add_argument("--ankle-torque", action="store_true", help="add a torque at a point foot (the papers' flat foot)")
    p.add_argument("--paper", action="store_true", help="the printed §5 settings (gains, fixed K, no probe bound)")
    p.add_argument(
        "--checkpoint",
        metavar="FILE",
        help="save the learner here every --every iterations, at the end and on Ctrl-C (default with --out DIR: DIR/checkpoint.npz)",
    )
    p.add_argument("--every", type=int, default=100, help="checkpoint period [iterations]")
    p.add_argument("--resume", action="store_true", help="continue the run saved in --checkpoint (or in --out DIR)")
    p.add_argument("--out", metavar="DIR", help="write Fig. 4-6 as PNG, the learned gait (.npz) and result.json")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    _view_args(p)
    p.set_defaults(func=cmd_learn)

    p = sub.add_parser("demo", help="the main job on bundled defaults")
    p.add_argument("--steps", type=_count, default=8, help="number of steps (default 8)")
    p.add_argument("--out", default=".", help="folder for the PNG figures (default: the current folder)")
    _view_args(p, default_html="pinbiped-demo.html")
    p.set_defaults(func=cmd_demo)
    return parser


def _join_negative_values(argv: list[str]) -> list[str]:
    """Let ``--x0 -0.27,0.27,...`` work: argparse would take the leading minus for an option."""
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        number = nxt[1:2].isdigit() or nxt[1:2] == "." or nxt[1:].lower() in ("inf", "infinity", "nan")
        if a.startswith("--") and "=" not in a and len(nxt) > 1 and nxt[0] == "-" and number:
            out.append(f"{a}={nxt}")
            i += 2
        else:
            out.append(a)
            i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    """Run one command; bad input: one line on stderr, exit 2; Ctrl-C at any moment: exit 130."""
    try:
        parser = build_parser()
        argv = sys.argv[1:] if argv is None else list(argv)
        if argv[:1] == ["urdf"]:  # its parameters are free-form --name value pairs
            args, rest = parser.parse_known_args(_join_negative_values(argv))
            args.params = [x for a in rest for x in (a.split("=", 1) if a.startswith("--") and "=" in a else [a])]
        else:
            args = parser.parse_args(_join_negative_values(argv))
        import_holding_sigint("pinocchio")  # boost.python's start-up code can swallow a Ctrl-C
        _view_options(args)  # every command that shows a walk: its options checked before the work
        return args.func(args)
    except PinbipedError as exc:
        print(f"pinbiped: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return interrupted()
    except BrokenPipeError:  # output piped into `head` and the like
        return 0
    except OSError as exc:  # the system refused a path or a write: a name too long, a full disk, no permission
        name = str(exc.filename or "")
        name = name if len(name) <= 80 else name[:40] + "..." + name[-20:]
        print(f"pinbiped: error: {exc.strerror or exc}" + (f": {name}" if name else ""), file=sys.stderr)
        return 2
    except Exception as exc:
        if caused_by_interrupt(exc):  # a Ctrl-C another library wrapped in its own exception
            return interrupted()
        raise


if __name__ == "__main__":
    sys.exit(main())
