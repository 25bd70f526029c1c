"""The ``Controller`` base class the simulator knows, and the walking ``Phase`` it is told.

A controller maps a batch of states to joint torques of the pinned models: columns are robots.
``phase`` tells each column's stance contact, step index and time since its step began; the
simulator calls ``on_impact`` once per touchdown of each robot. ``controller=None`` is passive
walking (no torque, and no per-stage call). The optional hooks have defaults here, so the
simulator, the CLI and sweeps call them without probing.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Phase(NamedTuple):
    """Per-robot walking phase. contact: stance contact index (B,); step: steps completed (B,);
    t_step: time since the step began [s] (B,); robot: index of each column in the batch (B,)."""

    contact: np.ndarray
    step: np.ndarray
    t_step: np.ndarray
    robot: np.ndarray


class Controller:
    """Base class of control laws: override ``torque``; the other hooks are optional."""

    def torque(self, t: np.ndarray, q: np.ndarray, v: np.ndarray, phase: Phase) -> np.ndarray:
        """Joint torques [N m], shape (nv, B), of the pinned models (masked by the actuation)."""
        raise NotImplementedError(f"{type(self).__name__} does not define torque()")

    def on_impact(self, robot: int, event) -> None:
        """Called after robot ``robot`` touched down (``event`` is a ``trajectory.Event``)."""

    def explain(self, robot: int) -> str | None:
        """Why the torque of ``robot`` is NaN (a singular law), or None. The simulator ends that
        robot's run with status 'error' and this as its reason."""
        return None

    def touchdown_window(self, robot: int, step: int) -> float | None:
        """The earliest time into the step [s] at which a touchdown counts (a planner that knows
        when it lands), or None: the spec's guard. A swing contact already at or below the ground
        when the window opens touches down then."""
        return None

    def initial_state(self, robot: int = 0) -> np.ndarray | None:
        """A start state in paper coordinates the controller is designed for (for robot ``robot`` of
        a batch), or None: the spec's."""
        return None

    def initial_contact(self, robot: int = 0) -> int | None:
        """The stance contact (index) that ``initial_state`` is expressed in, or None: the spec's."""
        return None

    def compiled(self, biped):
        """This law's compiled form for the C++ core (``pinbiped._core``) on ``biped``, or None (the
        default): the walk then runs on the Python engine, which calls ``torque`` per stage."""
        return None

    @property
    def has_touchdown_window(self) -> bool:
        """Whether this class overrides ``touchdown_window`` (the simulator then checks it each step)."""
        return type(self).touchdown_window is not Controller.touchdown_window


def start_state(biped, ctrl: Controller | None, robot: int = 0) -> tuple[int, np.ndarray]:
    """(stance contact index, paper-coordinate state) a walk of ``ctrl`` starts from: the
    controller's own start and its contact when it has one, else the spec's [initial]. The CLI and
    sweeps both start here."""
    from . import validate

    validate.biped(biped)
    validate.controller(ctrl, "ctrl")
    robot = validate.integer("robot", robot, 0)
    c, x = biped.default_state()
    x_ctrl = ctrl.initial_state(robot) if ctrl is not None else None
    if x_ctrl is not None:
        c_ctrl = ctrl.initial_contact(robot)
        x, c = x_ctrl, c if c_ctrl is None else int(c_ctrl)
    return c, np.array(x, dtype=float)
