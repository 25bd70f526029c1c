"""Work against precision of the integrators, on the passive compass (issue #26: lower the floor where
it is honest to).

The floor of a walk is its dynamics evaluations per walking step times their cost; at equal accuracy
(the largest error of any post-impact state after 100 steps <= 1e-8, against the Python engine at
rtol = atol = 1e-13) the integrator with the fewest evaluations per step lowers it.

- the engine's integrators, compiled: DOP853 with error control over a range of tolerances
  (rtol = atol), and fixed-step RK4 over a range of steps; evaluations counted by the core.
- scipy's alternatives on one single-support phase (the step from the fixed point's post-impact
  state to touchdown, located by ``solve_ivp``'s events; the mid-step scuff does not count, as in
  the engine's guard): RK45, DOP853, Radau and LSODA over a
  range of tolerances; the touchdown state's error against DOP853 at 1e-13 and their evaluations
  (``nfev``, with Radau's and LSODA's Jacobian evaluations counted as 2n more each).

A Taylor method (heyoka) is not in the comparison: it needs the dynamics as a symbolic expression,
not Pinocchio's algorithms, so it cannot walk a URDF. The winner is the cheapest setting that meets
the accuracy; ``bench_core.py`` times its walks at it (``--rtol``).

Run: python benchmarks/bench_precision.py [--json]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
import pinocchio as pin
from bench_core import FIXED_POINT, X0, compiled
from bench_walking import post_states
from scipy.integrate import solve_ivp

from pinbiped import Biped, SimOptions, core, simulate

TARGET = 1e-8
STEPS = 100


def engine_rows(biped) -> list[dict]:
    ref = post_states(simulate(biped, x0=X0, steps=STEPS, options=SimOptions(rtol=1e-13, atol=1e-13, record=False, engine="python")))
    settings = [("adaptive", {"rtol": r, "atol": r}) for r in (1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 6e-9, 3e-9, 1e-9, 3e-10, 1e-10, 1e-11)]
    settings += [("rk4", {"dt": dt}) for dt in (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4)]
    rows = []
    for method, kw in settings:
        opt = SimOptions(method=method, record=False, **kw)
        best = np.inf
        for _ in range(3):
            t, trs, evals = compiled(biped, X0[None], STEPS, opt, 1)
            best = min(best, t)
        tr = trs[0]
        err = float(np.abs(post_states(tr) - ref).max()) if tr.n_steps == STEPS else np.inf
        rows.append(
            {
                "integrator": f"pinbiped {method}",
                "setting": kw,
                "evals_per_step": evals / STEPS,
                "error": err,
                "us_per_step": 1e6 * best / STEPS,
            }
        )
    return rows


def scipy_rows(biped) -> list[dict]:
    """One single-support phase from the fixed point (pinned model, Pinocchio's ABA), to touchdown."""
    cm = biped.contacts[0]
    model, data = cm.model, cm.new_data()
    n = biped.nq
    q0, v0 = biped.from_view(0, FIXED_POINT)
    t_min = biped.spec.guard.min_step_time

    def f(t, x):
        return np.concatenate((x[n:], pin.aba(model, data, x[:n], x[n:], np.zeros(n))))

    ahead = 0.5 * biped.spec.guard.min_step_length

    def touchdown(t, x):  # the swing contact's height where a crossing counts (ahead of the stance point, after min_step_time)
        px, pz = cm.points.positions(x[:n, None])
        return pz[0, 0] if t >= t_min and px[0, 0] >= ahead else abs(pz[0, 0]) + 1.0

    touchdown.terminal, touchdown.direction = True, -1
    x0 = np.concatenate((q0, v0))

    def run(method, tol):
        return solve_ivp(f, (0.0, 5.0), x0, method=method, rtol=tol, atol=tol, events=touchdown)

    ref = run("DOP853", 1e-13).y_events[0][0]
    rows = []
    for method in ("RK45", "DOP853", "Radau", "LSODA"):
        for tol in (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11):
            sol = run(method, tol)
            if not sol.t_events[0].size:
                continue
            evals = sol.nfev + 2 * n * sol.njev
            err = float(np.abs(sol.y_events[0][0] - ref).max())
            rows.append(
                {"integrator": f"scipy {method}", "setting": {"rtol": tol, "atol": tol}, "evals_per_step": float(evals), "error": err}
            )
    return rows


def cheapest(rows: list[dict]) -> dict | None:
    ok = [r for r in rows if r["error"] <= TARGET]
    return min(ok, key=lambda r: r["evals_per_step"]) if ok else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if not core.available():
        print("pinbiped._core is not available (pip install . builds it)", file=sys.stderr)
        return 2
    biped = Biped.from_urdf("compass")
    eng, sci = engine_rows(biped), scipy_rows(biped)
    out = {"target_error": TARGET, "engine": eng, "scipy_one_step": sci}
    out["winner_engine"] = cheapest(eng)
    out["winner_per_integrator"] = {
        name: cheapest([r for r in eng + sci if r["integrator"] == name]) for name in dict.fromkeys(r["integrator"] for r in eng + sci)
    }
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"compass, {STEPS} steps from near the limit cycle (engine) and one step from it (scipy); target error {TARGET:g}")
    print("| integrator | setting | dynamics evaluations per step | error | us per step |")
    print("|---|---|---|---|---|")
    for r in eng + sci:
        setting = ", ".join(f"{k} {v:g}" for k, v in r["setting"].items())
        us = f"{r['us_per_step']:.1f}" if "us_per_step" in r else ""
        print(f"| {r['integrator']} | {setting} | {r['evals_per_step']:.1f} | {r['error']:.2e} | {us} |")
    print("cheapest meeting the target, per integrator:")
    for name, r in out["winner_per_integrator"].items():
        print(
            f"  {name}: "
            + ("none" if r is None else f"{r['setting']} -> {r['evals_per_step']:.1f} evaluations per step (error {r['error']:.1e})")
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
