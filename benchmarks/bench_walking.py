"""Passive compass walking speed: pinbiped (Pinocchio ABA) vs a hand-written closed-form numpy model
run through the very same integrator and hybrid loop; single robot vs a batch.

Work: 100 walking steps from near the limit cycle on slope 0.0525 rad. Accuracy: the largest
difference of any post-impact state from a tight reference (rtol = atol = 1e-13) over all steps.
Targets (issue 2, one core): single >= 500 steps/s, batched >= 3000 robot-steps/s, pinbiped no
slower than 1.5x the closed-form model. Run: python benchmarks/bench_walking.py [--json] [--batch N].
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from contextlib import contextmanager

import numpy as np

import pinbiped
from pinbiped import Biped, simulate, simulate_batch

SIM = sys.modules["pinbiped.simulate"]
FIXED_POINT = np.array([-0.27127461798, 0.27127461798, 1.09286681058, 0.37613459353])
X0 = FIXED_POINT + np.array([0.01, -0.01, 0.02, 0.0])


def closed_form_dynamics(g_vec, m=5.0, mH=10.0, l=1.0, a=0.5, b=0.5):
    """Hao et al. Eqs. 22-25 (zero torque) in the pinned coordinates (q0 = θ1, q1 = θ2 - θ1),
    vectorised over columns, with the slope as rotated gravity like pinbiped's."""
    gx, gz = g_vec[0], -g_vec[2]

    def dynamics(biped, dyn_class, Q, V, TAU, out):
        t1 = Q[0]
        t2 = Q[0] + Q[1]
        w1 = V[0]
        w2 = V[0] + V[1]
        c, s = np.cos(t1 - t2), np.sin(t1 - t2)
        M11 = mH * l**2 + m * a**2 + m * l**2
        M12 = -m * l * b * c
        M22 = m * b**2
        # gravity torques with gravity (gx, -gz): V = -(sum m_i g . r_i)
        G1 = -(mH * l + m * (a + l)) * (gz * np.sin(t1) + gx * np.cos(t1))
        G2 = m * b * (gz * np.sin(t2) + gx * np.cos(t2))
        r1 = -(-m * l * b * w2 * s) * w2 - G1
        r2 = -(m * l * b * w1 * s) * w1 - G2
        det = M11 * M22 - M12 * M12
        a1 = (M22 * r1 - M12 * r2) / det
        a2 = (M11 * r2 - M12 * r1) / det
        out[0] = a1
        out[1] = a2 - a1

    return dynamics


@contextmanager
def dynamics_replaced(fn):
    original = SIM.forward_dynamics
    SIM.forward_dynamics = fn
    try:
        yield
    finally:
        SIM.forward_dynamics = original


def best_time(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def post_states(tr):
    return np.array([e.x_post for e in tr.events])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--rtol", type=float, default=3e-9, help="adaptive tolerance of the timed runs (error <= 1e-8)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    biped = Biped.from_urdf("compass")
    ref = simulate(biped, x0=X0, steps=args.steps, rtol=1e-13, atol=1e-13, record=False)
    R = post_states(ref)

    def run_single():
        return simulate(biped, x0=X0, steps=args.steps, rtol=args.rtol, atol=args.rtol, record=False)

    t_pin, tr = best_time(run_single, args.repeat)
    err_pin = float(np.abs(post_states(tr) - R).max())
    closed = closed_form_dynamics(biped.contacts[0].model.gravity.linear)
    with dynamics_replaced(closed):
        t_np, tr_np = best_time(run_single, args.repeat)
    err_np = float(np.abs(post_states(tr_np) - R).max())

    rng = np.random.default_rng(0)
    X = FIXED_POINT + rng.normal(0.0, 0.005, (args.batch, 4))
    X[:, 1] = -X[:, 0]
    steps_b = max(10, args.steps // 5)

    def run_batch():
        return simulate_batch(biped, None, X, steps=steps_b, rtol=args.rtol, atol=args.rtol)

    t_b, trs = best_time(run_batch, max(1, args.repeat // 3))
    robot_steps = sum(t.n_steps for t in trs)
    with dynamics_replaced(closed):
        t_bn, trs_n = best_time(run_batch, max(1, args.repeat // 3))

    res = {
        "pinbiped_version": pinbiped.__version__,
        "steps": args.steps,
        "rtol": args.rtol,
        "single_steps_per_s": args.steps / t_pin,
        "single_error": err_pin,
        "closed_form_numpy_steps_per_s": args.steps / t_np,
        "closed_form_error": err_np,
        "ratio_pinbiped_time_over_numpy": t_pin / t_np,
        "batch": args.batch,
        "batched_robot_steps_per_s": robot_steps / t_b,
        "batched_numpy_robot_steps_per_s": sum(t.n_steps for t in trs_n) / t_bn,
        "batched_over_single_throughput": (robot_steps / t_b) / (args.steps / t_pin),
        "batched_all_walked": all(t.status == "ok" for t in trs),
        "targets": {"single_steps_per_s": 500, "batched_robot_steps_per_s": 3000, "max_ratio_to_numpy": 1.5, "max_error": 1e-8},
    }
    if args.json:
        print(json.dumps(res))
    else:
        print(f"passive compass, {args.steps} steps, adaptive DOP853 rtol=atol={args.rtol:g}")
        print(f"  pinbiped single     {res['single_steps_per_s']:8.1f} steps/s   max post-impact error {err_pin:.2e}")
        print(f"  closed-form numpy   {res['closed_form_numpy_steps_per_s']:8.1f} steps/s   max post-impact error {err_np:.2e}")
        print(f"  time ratio pinbiped/numpy = {res['ratio_pinbiped_time_over_numpy']:.2f}  (target <= 1.5)")
        print(
            f"  pinbiped batched ({args.batch})  {res['batched_robot_steps_per_s']:8.1f} robot-steps/s "
            f"(numpy model {res['batched_numpy_robot_steps_per_s']:.1f}); x{res['batched_over_single_throughput']:.1f} vs single"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
