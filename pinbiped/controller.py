"""The controller protocol the simulator knows, and the passive (zero-torque) controller.

A controller maps a batch of states to joint torques of the pinned models: columns are robots.
``phase`` tells each column's stance contact, step index and time since its step began; the
simulator calls ``on_impact`` once per touchdown of each robot. ``controller=None`` is passive
walking (no torque, and no per-stage call).
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np


class Phase(NamedTuple):
    """Per-robot walking phase. contact: stance contact index (B,); step: steps completed (B,);
    t_step: time since the step began [s] (B,); robot: index of each column in the batch (B,)."""

    contact: np.ndarray
    step: np.ndarray
    t_step: np.ndarray
    robot: np.ndarray


class Controller(Protocol):
    """What ``simulate`` needs from a control law."""

    def torque(self, t: np.ndarray, q: np.ndarray, v: np.ndarray, phase: Phase) -> np.ndarray:
        """Joint torques [N m], shape (nv, B), of the pinned models (masked by the actuation)."""
        ...

    def on_impact(self, robot: int, event) -> None:
        """Called after robot ``robot`` touched down (``event`` is a ``trajectory.Event``)."""
        ...

    # Optional: ``explain(robot) -> str | None``. A controller that cannot compute a torque (a
    # singular law) returns NaN for that robot; the simulator ends the robot's run with status
    # 'error' and, as its reason, what ``explain`` says.
    # Optional: ``touchdown_window(robot, step) -> float | None``: the earliest time into the step
    # [s] at which a touchdown counts (a planner that knows when it lands; None: the spec's guard).
    # A swing contact already at or below the ground when the window opens touches down then.
