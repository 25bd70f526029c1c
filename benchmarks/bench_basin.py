"""Basin of attraction of the passive compass on a G x G grid of initial states (θ_stance, θ̇_stance
after an impact; does it walk 20 steps?): points per second with the local sweep backend (batched
chunks on all cores) vs the same points one at a time through ``simulate``. Target: >= 20x.

Also the sweep's fraction of the dynamics' floor (issue #26, as bench_core.py measures it): the
dynamics evaluations the same points take (counted by the core, untimed) x one evaluation's cost
at a walk's states (measured right before the sweep) / the cores, against the sweep's wall time,
which includes starting the worker processes and writing the results.
Run: python benchmarks/bench_basin.py [--grid 64] [--json]"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_core import BASIN_OPTIONS, basin_states, compiled, evaluation_s
from bench_dynamics import walk_states

from pinbiped import Biped, SimOptions, simulate
from pinbiped.sweep import load_results, parse_sweep, run_sweep


def basin_evaluations(biped, g: int) -> int:
    """The dynamics evaluations of the sweep's points (compiled, counted by the core)."""
    return compiled(biped, basin_states(biped, g), 20, BASIN_OPTIONS)[2]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=64)
    ap.add_argument("--serial-sample", type=int, default=48, help="points timed one at a time")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    g = args.grid
    # the swing angle follows the stance one (a post-impact posture): x0.1 = -x0.0
    spec = parse_sweep(
        {
            "name": "basin",
            "robot": "compass",
            "steps": 20,
            "chunk": max(64, g * g // 4),
            "axes": {"x0.0": [-0.4, -0.15, g], "x0.2": [0.6, 1.8, g]},
            "tie": {"x0.1": ["x0.0", -1.0]},
        }
    )
    biped = Biped.from_urdf("compass")
    evals = basin_evaluations(biped, g)
    states = walk_states(biped)
    cost = evaluation_s(biped, states)
    out = Path(tempfile.mkdtemp()) / "basin"
    t0 = time.perf_counter()
    run_sweep(spec, out, progress=not args.json)
    t_sweep = time.perf_counter() - t0
    rows = load_results(out).to_pylist()
    walked = sum(r["walked"] for r in rows)
    cores = os.cpu_count() or 1
    rng = np.random.default_rng(0)
    pts = [{k[2:]: v for k, v in rows[i].items() if k.startswith("p:")} for i in rng.choice(len(rows), args.serial_sample, replace=False)]
    t0 = time.perf_counter()
    for p in pts:
        _, x = biped.default_state()
        x = x.copy()
        x[0], x[1], x[2] = p["x0.0"], -p["x0.0"], p["x0.2"]
        simulate(biped, None, x, steps=20, options=SimOptions(rtol=1e-8, atol=1e-8, record=False))
    t_serial = (time.perf_counter() - t0) / len(pts)
    shutil.rmtree(out.parent, ignore_errors=True)
    res = {
        "points": len(rows),
        "walked": walked,
        "sweep_points_per_s": len(rows) / t_sweep,
        "serial_points_per_s": 1 / t_serial,
        "ratio": (len(rows) / t_sweep) * t_serial,
        "target_ratio": 20,
        "evaluations": evals,
        "of_floor": evals * cost / cores / t_sweep,
    }
    if args.json:
        print(json.dumps(res))
    else:
        print(
            f"{g}x{g} basin: {walked} of {len(rows)} walk 20 steps; sweep {res['sweep_points_per_s']:.0f} pt/s, "
            f"one at a time {res['serial_points_per_s']:.1f} pt/s: ratio {res['ratio']:.1f}x (target 20x); "
            f"{res['of_floor']:.2f} of the dynamics' floor ({evals} evaluations on {cores} cores)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
