"""Satoh–Fujimoto ILC: wall time of a learning run of §5 on the kneed biped with torso (default
5000 iterations of the 2-step law with the paper's weights and steepest descent, two trials per
iteration plus line-search retries; the printed PD gains fall at once, so the default gains are
used) and the time per trial of the plant, vs a
straightforward per-sample Python loop of the same plant (paper coordinates converted at every
RK4 stage, as one would first write it), and one trial vs a batch of trials (threads across the
trials on the compiled core, one ``abaInParallel`` call per stage on the Python plant: what the
default learner's Jacobian runs), and the default learner
to convergence. Target (issue 6): 5000 iterations <= 120 s on 2 cores. And the run against the
dynamics' floor (issue #26, as bench_core.py measures it): its trials x 4 evaluations per RK4 step
x one evaluation's cost at the run's first and last trials' states (the cheaper), against the
run's wall time; target <= 1.4x.
Run: python benchmarks/bench_ilc.py [--iterations N] [--law 2step|3step] [--json]"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from bench_core import evaluation_s, trial_states

from pinbiped import Biped
from pinbiped.controllers.ilc import ILCLearner, ILCSettings


def naive_trial(biped: Biped, settings: ILCSettings, ubar: np.ndarray) -> np.ndarray:
    """The same closed loop Σ̄, integrated sample by sample with per-stage view conversions."""
    cm = biped.contacts[0]
    n = biped.nq
    kp, kd = np.array(settings.kp), np.array(settings.kd)
    h = settings.t1 / settings.samples

    def f(x, u):
        th = x[:n]
        dth = x[n:]
        q, v = biped.from_view(0, np.concatenate([th, dth]))
        uu = -kp * th - kd * dth + u
        a = cm.acceleration(q, v, cm.joint_torque(uu))
        return np.concatenate([dth, cm.to_view(q, a)[n:]])

    x = np.asarray(settings.x0, dtype=float)
    out = [x]
    for k in range(settings.samples):
        um = 0.5 * (ubar[k] + ubar[k + 1])
        k1 = f(x, ubar[k])
        k2 = f(x + 0.5 * h * k1, um)
        k3 = f(x + 0.5 * h * k2, um)
        k4 = f(x + h * k3, ubar[k + 1])
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x)
    return np.array(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=5000, help="learning updates (default 5000, §5)")
    ap.add_argument("--law", choices=["2step", "3step"], default="2step", help="iteration law (default 2step, §5)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args()
    biped = Biped.from_urdf("kneed_torso")
    paper = ILCSettings.paper()
    settings = ILCSettings.default(biped, law=args.law, weights=paper.weights, optimizer="steepest", smooth=0.0, excite=0.0)
    learner = ILCLearner(biped, settings)
    u = np.zeros((settings.samples + 1, biped.nq))
    reps = 20
    t0 = time.perf_counter()
    for _ in range(reps):
        e = learner.plant.run(learner.x0, u)
    t_trial = (time.perf_counter() - t0) / reps
    t0 = time.perf_counter()
    for _ in range(3):
        x = naive_trial(biped, settings, u)
    t_naive = (time.perf_counter() - t0) / 3
    agree = float(np.abs(x[:, : biped.nq] - e.y).max())
    U = np.random.default_rng(0).normal(0.0, 1.0, (46, settings.samples + 1, biped.nq))  # the LM batch: 45 + 1
    t0 = time.perf_counter()
    learner.plant.run_batch(learner.x0, U)
    t_batch = (time.perf_counter() - t0) / len(U)
    lm = ILCLearner(biped, ILCSettings.default(biped)).run(1000)  # broyden: trials to a walking gait
    full = ILCLearner(biped, ILCSettings.default(biped, optimizer="lm")).run(1000)  # probes every iteration
    learner.start()
    before = evaluation_s(biped, trial_states(learner))
    res = learner.run(args.iterations)
    cost = min(before, evaluation_s(biped, trial_states(learner)))
    floor_s = res.trials * 4 * learner.plant.sub * learner.plant.samples * cost
    doc = {
        "iterations": res.iterations,
        "law": args.law,
        "samples": settings.samples,
        "trials": res.trials,
        "status": res.status,
        "wall_s": res.seconds,
        "s_per_trial_in_run": res.seconds / max(1, res.trials),
        "plant_trial_ms": 1e3 * t_trial,
        "naive_trial_ms": 1e3 * t_naive,
        "speedup_vs_naive": t_naive / t_trial,
        "naive_agreement_rad": agree,
        "batched_trial_ms": 1e3 * t_batch,
        "speedup_batched": t_trial / t_batch,
        "default_broyden": {"status": lm.status, "iterations": lm.iterations, "trials": lm.trials, "wall_s": lm.seconds},
        "lm": {"status": full.status, "iterations": full.iterations, "trials": full.trials, "wall_s": full.seconds},
        "trials_ratio_lm_over_broyden": full.trials / lm.trials,
        "target_s": 120.0,
        "floor_s": floor_s,
        "of_floor": res.seconds / floor_s,
        "target_of_floor": 1.4,
        "final_cost": res.cost_history[-1],
    }
    if args.json:
        json.dump(doc, sys.stdout)
        print()
    else:
        print(
            f"{res.iterations} iterations ({args.law}, {res.trials} trials of {settings.samples} RK4 steps): {res.seconds:.1f} s "
            f"(target 120 s), status {res.status}; {res.seconds / floor_s:.2f}x the dynamics' floor of {floor_s:.1f} s (target 1.4x)\n"
            f"one trial: {1e3 * t_trial:.2f} ms; per-sample Python loop {1e3 * t_naive:.2f} ms; ratio {t_naive / t_trial:.1f}x "
            f"(same outputs to {agree:.1e} rad); in a batch of {len(U)} {1e3 * t_batch:.2f} ms per trial "
            f"({t_trial / t_batch:.1f}x)\n"
            f"default learner (broyden): {lm.status} after {lm.iterations} iterations, {lm.trials} trials, {lm.seconds:.1f} s; "
            f"lm (probes every iteration): {full.iterations} iterations, {full.trials} trials, {full.seconds:.1f} s: "
            f"{full.trials / lm.trials:.1f}x the trials"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
