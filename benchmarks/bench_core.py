"""The compiled core (``pinbiped._core``) against the Python engine, in one run on this machine.

- single: passive compass, 100 steps from near the limit cycle, at equal accuracy (largest error of
  any post-impact state against a tight reference, rtol = atol = 1e-13); target >= 30x (Drake is
  not installed here: the Python engine is the comparison).
- batched: 1024 robots, 20 steps each, compiled (threads across robots, then on one thread) vs
  the Python engine's batch (one abaInParallel call per stage).
- basin: the 64 x 64 passive-compass basin (20 steps per point) as one batch, both engines;
  most points fall within a step or two, so its floor counts the evaluations actually made.
- ilc: §5's iterations of the 2-step law on the kneed biped with torso (the compiled plant), and
  the same learner's time per trial on the Python plant.
- floor: what the dynamics alone cost (issue #26's yardstick). Each compiled path counts the
  dynamics evaluations it made (``compiled_walk(evaluations=...)``; the ILC trial: 4 per RK4
  step); times the C++ cost of one evaluation (``_core.dynamics_seconds``: the core's CRBA +
  Cholesky, at the states of a recorded walk, or of an ILC trial, in turn; the world-convention
  CRBA and pinocchio::aba beside it, bench_dynamics.py; and, for comparison,
  ``dynamics_us_one_state``: one state over and over), divided by the cores the path runs on,
  is the fastest the path can be. The cost is measured right before each timed run (this
  machine's speed drifts), and ``floor.X_of_floor`` = that time / the run's time, the best of
  the runs (target >= 0.7 each);
  ``floor.thread_scaling``: the batch's rate on all cores / (cores x its rate on one thread);
  ``floor.ilc_5000_of_floor``: §5's 5000 iterations' wall time / their floor (target <= 1.4).
Run: python benchmarks/bench_core.py [--json | --markdown] [--ilc-iterations 5000] [--python-ilc-iterations 200]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
from bench_dynamics import WAYS, dynamics_us, walk_states
from bench_walking import best_time, post_states  # the same timing and error measure as the walking benchmark

from pinbiped import Biped, SimOptions, core, simulate, simulate_batch

FIXED_POINT = np.array([-0.27127461798, 0.27127461798, 1.09286681058, 0.37613459353])
X0 = FIXED_POINT + np.array([0.01, -0.01, 0.02, 0.0])


def compiled(biped, X, steps, opt, threads=None):
    """The compiled walks of view states X (B, 2n) as ``simulate_batch`` runs them, timed: (seconds,
    trajectories, dynamics evaluations)."""
    n = biped.nq
    P = np.empty((2 * n, len(X)))
    for b, x in enumerate(X):
        P[:n, b], P[n:, b] = biped.from_view(0, x)
    evals = []
    t0 = time.perf_counter()
    trs = core.compiled_walk(biped, None, P, np.zeros(len(X), int), steps, np.inf, opt, None, threads=threads, evaluations=evals)
    return time.perf_counter() - t0, trs, sum(evals)


def evaluation_s(biped, states, calls=20000) -> float:
    """Seconds per dynamics evaluation (the core's CRBA + Cholesky) at ``states``, best of three."""
    return min(dynamics_us(biped, 0, states, calls) for _ in range(3)) / 1e6


def paired(biped, states, X, steps, opt, repeat, cores, threads=None):
    """Compiled walks timed ``repeat`` times, each right after its own measure of the evaluation cost
    (this machine's speed drifts by tens of percent within a minute): the best run's (seconds,
    trajectories, evaluations) and the best fraction of the floor, evaluations x cost / cores /
    seconds."""
    best, frac = None, 0.0
    for _ in range(repeat):
        c = evaluation_s(biped, states)
        run = compiled(biped, X, steps, opt, threads)
        frac = max(frac, run[2] * c / cores / run[0])
        best = run if best is None or run[0] < best[0] else best
    return best, frac


def single(biped, states, args):
    ref = post_states(simulate(biped, x0=X0, steps=100, options=SimOptions(rtol=1e-13, atol=1e-13, record=False, engine="python")))
    opt = SimOptions(rtol=args.rtol, atol=args.rtol, record=False)
    (t, (tr,), evals), frac = paired(biped, states, X0[None], 100, opt, args.repeat * 4, 1, 1)
    out = {"compiled": {"steps_per_s": 100 / t, "error": float(np.abs(post_states(tr) - ref).max()), "seconds": t, "evaluations": evals}}
    out["compiled"]["of_floor"] = frac
    t, tr = best_time(lambda: simulate(biped, x0=X0, steps=100, options=opt.but(engine="python")), args.repeat)
    out["python"] = {"steps_per_s": 100 / t, "error": float(np.abs(post_states(tr) - ref).max())}
    out["ratio"] = out["compiled"]["steps_per_s"] / out["python"]["steps_per_s"]
    return out


def batched(biped, states, args, cores):
    rng = np.random.default_rng(0)
    X = FIXED_POINT + rng.normal(0.0, 0.005, (args.batch, 4))
    X[:, 1] = -X[:, 0]
    opt = SimOptions(rtol=args.rtol, atol=args.rtol, record=False)
    out = {}
    for key, threads in (("compiled", None), ("compiled_one_thread", 1)):
        (t, trs, evals), frac = paired(biped, states, X, 20, opt, 3, cores if threads is None else 1, threads)
        out[key] = {"robot_steps_per_s": sum(tr.n_steps for tr in trs) / t, "seconds": t, "evaluations": evals, "of_floor": frac}
    t, trs = best_time(lambda: simulate_batch(biped, None, X, steps=20, options=opt.but(engine="python")), 1)
    out["python"] = {"robot_steps_per_s": sum(tr.n_steps for tr in trs) / t}
    out["ratio"] = out["compiled"]["robot_steps_per_s"] / out["python"]["robot_steps_per_s"]
    return out


BASIN_OPTIONS = SimOptions(rtol=1e-8, atol=1e-8, record=False)  # a sweep's default tolerance


def basin_states(biped, g: int) -> np.ndarray:
    """The G x G basin's view states (G*G, 2n): stance angle -0.4..-0.15 rad (the swing one its
    mirror, a post-impact posture) by stance rate 0.6..1.8 rad/s, as bench_basin.py's sweep."""
    a, b = np.meshgrid(np.linspace(-0.4, -0.15, g), np.linspace(0.6, 1.8, g), indexing="ij")
    _, x = biped.default_state()
    X = np.tile(x, (g * g, 1))
    X[:, 0], X[:, 1], X[:, 2] = a.ravel(), -a.ravel(), b.ravel()
    return X


def basin(biped, states, args, cores):
    g = args.grid
    X, opt = basin_states(biped, g), BASIN_OPTIONS
    (t, trs, evals), frac = paired(biped, states, X, 20, opt, 3, cores)
    out = {"compiled": {"points_per_s": g * g / t, "walked": sum(tr.n_steps == 20 for tr in trs), "seconds": t, "evaluations": evals}}
    out["compiled"].update(steps_taken=sum(tr.n_steps for tr in trs), of_floor=frac)
    t, trs = best_time(lambda: simulate_batch(biped, None, X, steps=20, options=opt.but(engine="python")), 1)
    out["python"] = {"points_per_s": g * g / t, "walked": sum(tr.n_steps == 20 for tr in trs)}
    out["ratio"] = out["compiled"]["points_per_s"] / out["python"]["points_per_s"]
    out["same_basin"] = out["compiled"]["walked"] == out["python"]["walked"]
    return out


def trial_states(learner) -> tuple[np.ndarray, np.ndarray]:
    """The pinned states (Q, V) (nq, K), (nv, K) of an ILC learner's current trial."""
    Q, V, _ = learner.plant.pinned(learner.current)
    return np.ascontiguousarray(Q.T), np.ascontiguousarray(V.T)


def ilc(args):
    """§5's learner on both plants; the compiled run's floor: its trials x 4 evaluations per RK4 step
    x the evaluation cost at its first and its last trial's states (the cheaper of the two)."""
    from pinbiped.controllers.ilc import ILCLearner, ILCSettings

    biped = Biped.from_urdf("kneed_torso")
    paper = ILCSettings.paper()
    settings = ILCSettings.default(biped, law="2step", weights=paper.weights, optimizer="steepest", smooth=0.0, excite=0.0)

    out = {}
    for engine, iterations in (("compiled", args.ilc_iterations), ("python", args.python_ilc_iterations)):
        learner = ILCLearner(biped, settings)
        learner.plant.options = learner.plant.options.but(engine=engine if engine == "python" else "auto")
        if engine == "compiled":
            learner.start()
            before = evaluation_s(biped, trial_states(learner))
        res = learner.run(iterations)
        out[engine] = {"iterations": res.iterations, "trials": res.trials, "wall_s": res.seconds}
        out[engine]["ms_per_trial"] = 1e3 * res.seconds / res.trials
        if engine == "compiled":
            rk4 = learner.plant.sub * learner.plant.samples
            c = min(before, evaluation_s(biped, trial_states(learner)))
            out.update(rk4_steps_per_trial=rk4, trial_floor_ms=1e3 * 4 * rk4 * c)
    out["ratio_per_trial"] = out["python"]["ms_per_trial"] / out["compiled"]["ms_per_trial"]
    return out


def floor(biped, states, res, args, cores):
    """The dynamics' own cost and each path's fraction of it (see the module docstring)."""
    from pinbiped.dynamics import forward_dynamics

    calls = [0]

    def counting(*a):
        calls[0] += 1
        return forward_dynamics(*a)

    simulate(biped, x0=X0, steps=100, options=SimOptions(rtol=args.rtol, atol=args.rtol, record=False, engine="python"), dynamics=counting)
    per_step = calls[0] / 100
    ways = {name: min(dynamics_us(biped, how, states, 100000) for _ in range(3)) for how, name in enumerate(WAYS)}
    one = (states[0][:, :1], states[1][:, :1])
    s, b, g, i = res["single"]["compiled"], res["batched"], res["basin"]["compiled"], res["ilc"]
    floor_single = 1.0 / (per_step * ways["crba_local"] / 1e6)  # steps/s on one core
    trials_5000 = i["compiled"]["trials"] / max(1, i["compiled"]["iterations"]) * 5000
    wall_5000 = i["compiled"]["wall_s"] * 5000 / max(1, i["compiled"]["iterations"])
    return {
        "dynamics_per_step": per_step,
        "dynamics_per_step_compiled": s["evaluations"] / 100,
        "dynamics_us": ways,
        "dynamics_us_one_state": min(dynamics_us(biped, 0, one, 100000) for _ in range(3)),
        "cores": cores,
        "floor_steps_per_s_one_core": floor_single,
        "compiled_single_of_floor": s["of_floor"],
        "batched_of_floor": b["compiled"]["of_floor"],
        "batched_one_thread_of_floor": b["compiled_one_thread"]["of_floor"],
        "thread_scaling": b["compiled"]["robot_steps_per_s"] / (cores * b["compiled_one_thread"]["robot_steps_per_s"]),
        "basin_of_floor": g["of_floor"],
        "basin_dynamics_per_point": g["evaluations"] / (args.grid * args.grid),
        "ilc_trial_floor_ms": i["trial_floor_ms"],
        "ilc_of_floor": i["trial_floor_ms"] / i["compiled"]["ms_per_trial"],
        "ilc_5000_floor_s": trials_5000 * i["trial_floor_ms"] / 1e3,
        "ilc_5000_of_floor": wall_5000 / (trials_5000 * i["trial_floor_ms"] / 1e3),
        "best_single_ratio": floor_single / res["single"]["python"]["steps_per_s"],
        "best_batched_ratio": cores * floor_single / res["batched"]["python"]["robot_steps_per_s"],
    }


def machine() -> str:
    """This run's machine, date and commit, for a table's caption."""
    import datetime
    import platform
    import subprocess

    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    cpu = platform.processor() or platform.machine()
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        cpu = next(line.split(":", 1)[1].strip() for line in lines if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores, load {load:.1f}, {datetime.date.today().isoformat()}, commit {commit}"


def markdown(res: dict, args) -> str:
    """The README's table of the paths against their floor, from this run."""
    s, b, g, i, f = res["single"], res["batched"], res["basin"], res["ilc"], res["floor"]
    rows = [
        ("single passive compass, 100 steps", f"{s['compiled']['steps_per_s']:.0f} steps/s", f["compiled_single_of_floor"], ">= 0.7"),
        (
            f"batched, {args.batch} robots x 20 steps, {f['cores']} threads",
            f"{b['compiled']['robot_steps_per_s']:.0f} robot-steps/s",
            f["batched_of_floor"],
            ">= 0.7",
        ),
        (
            "the same on one thread",
            f"{b['compiled_one_thread']['robot_steps_per_s']:.0f} robot-steps/s",
            f["batched_one_thread_of_floor"],
            "",
        ),
        (
            f"{args.grid} x {args.grid} basin ({g['compiled']['walked']} walk; {f['basin_dynamics_per_point']:.0f} evaluations per point)",
            f"{g['compiled']['points_per_s']:.0f} points/s",
            f["basin_of_floor"],
            ">= 0.7",
        ),
        (
            f"ILC trial ({i['rk4_steps_per_trial']} RK4 steps, kneed biped with torso)",
            f"{i['compiled']['ms_per_trial']:.2f} ms",
            f["ilc_of_floor"],
            ">= 0.7",
        ),
    ]
    lines = [
        f"bench_core.py on {machine()}; the floor: {f['dynamics_per_step_compiled']:.1f} evaluations per compass step at "
        f"{f['dynamics_us']['crba_local']:.2f} us (one state over and over: {f['dynamics_us_one_state']:.2f} us)",
        "",
        "| path | compiled | fraction of its floor | target |",
        "|---|---|---|---|",
    ]
    lines += [f"| {what} | {rate} | {frac:.2f} | {target} |" for what, rate, frac, target in rows]
    wall = i["compiled"]["wall_s"] * 5000 / i["compiled"]["iterations"]
    lines.append(
        f"| §5's 5000 ILC iterations ({i['compiled']['trials']} trials) | {wall:.1f} s "
        f"| {f['ilc_5000_of_floor']:.2f}x its floor of {f['ilc_5000_floor_s']:.1f} s | <= 1.4x |"
    )
    lines.append(f"| thread scaling of the batch | {f['thread_scaling']:.2f} | | |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rtol", type=float, default=3e-9, help="adaptive tolerance of the timed walks (error <= 1e-8)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--grid", type=int, default=64)
    ap.add_argument("--ilc-iterations", type=int, default=5000)
    ap.add_argument("--python-ilc-iterations", type=int, default=200, help="iterations timed on the Python plant (per-trial time)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--markdown", action="store_true", help="print the README's table from this run")
    args = ap.parse_args(argv)
    if not core.available():
        print("pinbiped._core is not available (pip install . builds it)", file=sys.stderr)
        return 2
    biped = Biped.from_urdf("compass")
    states, cores = walk_states(biped), min(os.cpu_count() or 1, args.batch)
    res = {"single": single(biped, states, args), "batched": batched(biped, states, args, cores)}
    res["basin"] = basin(biped, states, args, cores)
    res["ilc"] = ilc(args)
    res["floor"] = floor(biped, states, res, args, cores)
    res["targets"] = {"single_ratio": 30, "X_of_floor": 0.7, "ilc_5000_of_floor": 1.4}
    if args.json:
        print(json.dumps(res))
        return 0
    if args.markdown:
        print(markdown(res, args))
        return 0
    s, b, g, i, f = res["single"], res["batched"], res["basin"], res["ilc"], res["floor"]
    print(
        f"single compass, 100 steps: compiled {s['compiled']['steps_per_s']:.0f} steps/s (error {s['compiled']['error']:.1e}), "
        f"Python {s['python']['steps_per_s']:.0f} steps/s (error {s['python']['error']:.1e}): {s['ratio']:.1f}x (target 30x)\n"
        f"batched ({args.batch}): compiled {b['compiled']['robot_steps_per_s']:.0f} robot-steps/s, "
        f"Python {b['python']['robot_steps_per_s']:.0f}: {b['ratio']:.1f}x\n"
        f"basin {args.grid}x{args.grid}: compiled {g['compiled']['points_per_s']:.0f} points/s, Python {g['python']['points_per_s']:.0f}: "
        f"{g['ratio']:.1f}x, same basin: {g['same_basin']}\n"
        f"ILC 2-step law: {i['compiled']['iterations']} iterations, {i['compiled']['trials']} trials in {i['compiled']['wall_s']:.1f} s "
        f"; per trial {i['compiled']['ms_per_trial']:.2f} ms vs Python plant {i['python']['ms_per_trial']:.2f} ms: "
        f"{i['ratio_per_trial']:.1f}x\n"
        f"floor: {f['dynamics_per_step_compiled']:.1f} dynamics evaluations per walking step at {f['dynamics_us']['crba_local']:.2f} us "
        f"each (pinocchio::aba {f['dynamics_us']['aba_local']:.2f} us), {f['cores']} cores. Fraction of the floor (target >= 0.7): single "
        f"{f['compiled_single_of_floor']:.2f}, batched {f['batched_of_floor']:.2f} (one thread {f['batched_one_thread_of_floor']:.2f}, "
        f"thread scaling {f['thread_scaling']:.2f}), basin {f['basin_of_floor']:.2f} ({f['basin_dynamics_per_point']:.0f} evaluations "
        f"per point), ILC trial {f['ilc_of_floor']:.2f} (floor {f['ilc_trial_floor_ms']:.2f} ms); 5000 ILC iterations "
        f"{f['ilc_5000_of_floor']:.2f}x their floor of {f['ilc_5000_floor_s']:.1f} s (target <= 1.4)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
