"""Which forward dynamics is cheapest for a pinned planar model: the four ways the compiled core
can evaluate it (``_core.dynamics_seconds``), per robot.

CRBA (local or world convention) with the nonlinear effects and Pinocchio's sparse Cholesky of M,
or ABA (local or world convention): the same accelerations to rounding. The flow uses the local
CRBA below ``pinbiped.core.ABA_FROM_NV`` joints and the world ABA from there; this table is the
evidence for that choice (issue #26: "the cheaper dynamics per model size chosen per robot").
Each number is the best of ``--repeat`` loops of ``--calls`` evaluations at the states of a short
walk from the robot's default state (``walk_states``), visited in turn (one state over and over
costs the same within this machine's noise: bench_core's ``dynamics_us_one_state``); the four
ways are measured in turn, so that a slow moment of the machine does not favour one.

Run: python benchmarks/bench_dynamics.py [ROBOT ...] [--calls N] [--repeat K] [--json]
(ROBOT: bundled names or URDFs with their specs; default: the bundled robots)
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from pinbiped import Biped, PinbipedError, SimOptions, core, simulate
from pinbiped.robot import bundled_robots

WAYS = ("crba_local", "crba_world", "aba_local", "aba_world")  # _core.dynamics_seconds' `how`, in order


def walk_states(biped, steps: int = 4, t_max: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """(Q, V) (nq, K), (nv, K): the states on contact 0 of a recorded walk from the robot's default
    state (a passive walk, or its fall)."""
    tr = simulate(biped, x0=biped.default_state()[1], steps=steps, t_max=t_max, options=SimOptions(record=True))
    on = tr.contact == 0
    return np.ascontiguousarray(tr.q[on].T), np.ascontiguousarray(tr.v[on].T)


def dynamics_us(biped, how: int, states, calls: int) -> float:
    """Microseconds per evaluation of ``how`` (a ``WAYS`` index) at ``states`` (``walk_states``)."""
    Q, V = states
    return 1e6 * core.extension().dynamics_seconds(biped.contacts[0].model, Q, V, np.zeros(biped.nq), calls, how)


def measure(name: str, calls: int, repeat: int) -> dict:
    b = Biped.from_urdf(name)
    states = walk_states(b)
    model = b.contacts[0].model
    us = dict.fromkeys(WAYS, np.inf)
    for _ in range(repeat):  # interleaved, so that a slow moment of the machine does not favour one way
        for how, w in enumerate(WAYS):
            us[w] = min(us[w], dynamics_us(b, how, states, calls))
    return {"robot": b.name, "nv": model.nv, "us": us, "cheapest": min(us, key=us.get)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", help="bundled names or URDF paths (default: the bundled robots)")
    ap.add_argument("--calls", type=int, default=100000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if not core.available():
        print("pinbiped._core is not available (pip install . builds it)", file=sys.stderr)
        return 2
    rows = []
    for name in args.robots or bundled_robots():
        try:
            rows.append(measure(name, args.calls, args.repeat))
        except PinbipedError as e:
            print(f"{name}: {e}", file=sys.stderr)
    if args.json:
        print(json.dumps(rows))
        return 0
    print("| robot | nv | " + " | ".join(f"{w} [us]" for w in WAYS) + " | cheapest |")
    print("|---|---|" + "---|" * len(WAYS) + "---|")
    for r in rows:
        print(f"| {r['robot']} | {r['nv']} | " + " | ".join(f"{r['us'][w]:.3f}" for w in WAYS) + f" | {r['cheapest']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
