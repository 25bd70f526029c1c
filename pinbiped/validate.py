"""Checks of the values given at pinbiped's entry points (the Python API and the command line).

Each check returns the value in its working type or raises one ``PinbipedError`` naming the
argument, the value given and the valid range. They run once, where a call enters the library
(``simulate``, ``simulate_batch``, ``Biped.from_urdf``, ``impact``, the Poincaré tools, the viewer),
never in the integration loop. The caps on work that would otherwise run without end are here too.
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING

from .errors import PinbipedError

if TYPE_CHECKING:
    from pathlib import Path

    import numpy as np

    from .robot import Biped

MAX_STEPS = 100_000  # simulated steps in one call (a walk of 1e5 steps is hours of walking)
MAX_CYCLE = 16  # steps per period of a fixed point (each Newton iteration simulates 2 d + 1 cycles)
MAX_STROBE = 200  # still poses drawn by the viewer
MAX_SPOKES = 64  # spokes of a parametric rimless wheel (each is a contact with its own pinned models)
MIN_STEP = 1e-6  # smallest RK4 step or adaptive max_step [s]: 1e6 integration steps per simulated second
TOLERANCE_RANGE = (1e-14, 1e-3)  # integration tolerances [-]: below, round-off; above, no accuracy


def _shown(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_real(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return "finite"


def number(
    name: str,
    value: object,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    infinite: bool = False,
) -> float:
    """A real number (not bool, complex or text) within the bounds; finite unless ``infinite``
    allows +-inf (a bound like ``t_max = inf``)."""
    ok = _is_real(value) and not math.isnan(value)
    if ok:
        v = float(value)
        ok = (math.isfinite(v) or infinite) and not (
            (lo is not None and (v < lo or (lo_open and v == lo))) or (hi is not None and (v > hi or (hi_open and v == hi)))
        )
    if not ok:
        what = "a number" if infinite else "a finite number"
        rng = _interval(lo, hi, lo_open, hi_open)
        rng = "" if rng == "finite" else (" in " if rng[0] in "[(" else " ") + rng
        raise PinbipedError(f"{name} must be {what}{rng}, got {_shown(value)}")
    return v


def integer(name: str, value: object, lo: int, hi: int | None = None) -> int:
    """A whole number (an int, or a float with no fractional part) in lo..hi."""
    ok = _is_real(value) and math.isfinite(float(value)) and float(value) == int(value)
    if ok:
        v = int(value)
        ok = v >= lo and (hi is None or v <= hi)
    if not ok:
        rng = f"in {lo}..{hi}" if hi is not None else f">= {lo}"
        raise PinbipedError(f"{name} must be a whole number {rng}, got {_shown(value)}")
    return v


def choice(name: str, value: object, choices) -> object:
    """One of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise PinbipedError(f"unknown {name} {_shown(value)}; choose one of {', '.join(map(str, choices))}")
    return value


def biped(value: object, name: str = "biped", arguments=None) -> Biped:
    """A ``Biped`` (from ``Biped.from_urdf``); also a rule of ``checked``."""
    from .robot import Biped

    if not isinstance(value, Biped):
        raise PinbipedError(f"{name} must be a Biped (pinbiped.Biped.from_urdf(...)), got {type(value).__name__}")
    return value


CONTROLLER_HOOKS = ("torque", "on_impact", "explain", "touchdown_window", "initial_state", "initial_contact", "compiled")


def controller(value: object, name: str = "controller"):
    """None (passive) or a controller: the whole protocol the engines, the CLI and sweeps call
    (``pinbiped.Controller``'s methods, ``CONTROLLER_HOOKS``, and its ``has_touchdown_window``),
    checked here once rather than met as an AttributeError mid-walk."""
    if value is None:
        return None
    missing = [m for m in CONTROLLER_HOOKS if not callable(getattr(value, m, None))]
    if not isinstance(getattr(value, "has_touchdown_window", None), bool):
        missing.append("has_touchdown_window")
    if missing:
        raise PinbipedError(
            f"{name} must be None or a pinbiped.Controller (subclass it: its optional hooks have defaults),"
            f" got {type(value).__name__} (no {', '.join(missing)})"
        )
    return value


def options(value: object, name: str = "options"):
    """A ``SimOptions``."""
    from .options import SimOptions

    if not isinstance(value, SimOptions):
        raise PinbipedError(f"{name} must be a SimOptions (pinbiped.SimOptions(rtol=1e-10), ...), got {type(value).__name__}")
    return value


def progress(value: object, name: str = "progress", arguments=None):
    """None or a tqdm-like object (a callable ``update``)."""
    if value is not None and not callable(getattr(value, "update", None)):
        raise PinbipedError(f"{name} must be None or a tqdm-like object with update(n), got {type(value).__name__}")
    return value


def dynamics(value: object, name: str = "dynamics"):
    """None (Pinocchio's) or a function dynamics(biped, classes, q, v, tau, out)."""
    if value is not None and not callable(value):
        raise PinbipedError(f"{name} must be None or a function (biped, classes, q, v, tau, out) -> None, got {type(value).__name__}")
    return value


def contact(robot: Biped, value: object, name: str = "contact") -> int:
    """A stance contact, by frame name or index, of this robot."""
    names = [c.name for c in robot.contacts]
    if isinstance(value, str):
        if value not in names:
            raise PinbipedError(f"{name} '{value}' is not a contact of {robot.name}; its contacts: {', '.join(names)}")
        return names.index(value)
    return integer(f"{name} (index into {robot.name}'s contacts {', '.join(names)})", value, 0, len(names) - 1)


def contacts(robot: Biped, value: object, count: int) -> np.ndarray:
    """Stance contacts of a batch of ``count`` robots: one for all (name or index), or one each."""
    import numpy as np

    if isinstance(value, str):
        return np.full(count, contact(robot, value), dtype=int)
    try:
        a = np.asarray(value)
    except (ValueError, TypeError):  # ragged nested lists
        raise PinbipedError(f"contacts must be one contact or one per robot ({count}), got a ragged {type(value).__name__}") from None
    if a.ndim == 0:
        return np.full(count, contact(robot, a.item()), dtype=int)
    if a.ndim != 1 or len(a) != count:
        raise PinbipedError(f"contacts must be one contact or one per robot ({count}), got shape {a.shape}")
    if a.dtype.kind in "iu" and a.min() >= 0 and a.max() < len(robot.contacts):  # the usual case, at once
        return a.astype(int)
    return np.array([contact(robot, c, "contacts entry") for c in a.tolist()], dtype=int)


def array(name: str, value: object, shape: tuple[int | None, ...]) -> np.ndarray:
    """A finite real array of this shape (None: any length >= 1 on that axis)."""
    import numpy as np

    try:
        a = np.asarray(value)
    except (ValueError, TypeError):  # ragged nested lists
        raise PinbipedError(f"{name} must be an array of shape {_shape(shape)}, got a ragged {type(value).__name__}") from None
    if a.dtype.kind not in "biuf" or a.dtype.kind == "b":
        raise PinbipedError(f"{name} must hold real numbers, got {a.dtype} values ({_shown(value)})")
    if a.ndim != len(shape) or any(s is not None and n != s for n, s in zip(a.shape, shape)) or 0 in a.shape:
        if len(shape) == 1 and shape[0] is not None:
            raise PinbipedError(f"{name} needs {shape[0]} numbers, got {a.size} (shape {a.shape})")
        raise PinbipedError(f"{name} must have shape {_shape(shape)}, got {a.shape}")
    a = a.astype(float)
    if not np.isfinite(a).all():
        raise PinbipedError(f"{name} has a non-finite entry: {_shown(a.tolist())}")
    return a


def rows(name: str, value: object, n: int) -> np.ndarray:
    """One row or rows of ``n`` finite real numbers, as a 2-D float array (B, n)."""
    import numpy as np

    try:
        a = np.asarray(value)
    except (ValueError, TypeError):  # ragged nested lists
        raise PinbipedError(f"{name} must be one row or rows of {n} numbers, got a ragged {type(value).__name__}") from None
    return array(name, a[None, :] if a.ndim == 1 else a, (None, n))


def _shape(shape) -> str:
    return "(" + ", ".join("B" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


def state(robot: Biped, value: object, name: str = "x0") -> np.ndarray:
    """One state in paper coordinates: 2 nq finite numbers [rad, rad/s]."""
    return array(f"{name} ({robot.name}: {', '.join(robot.view_names)})", value, (2 * robot.nq,))


def states(robot: Biped, value: object, name: str = "X0") -> np.ndarray:
    """A batch of states in paper coordinates, shape (B, 2 nq) with B >= 1 (one state is one row)."""
    import numpy as np

    try:
        if np.ndim(value) == 1:
            value = np.asarray(value)[None, :]
    except ValueError:  # ragged: array() names it
        pass
    return array(f"{name} ({robot.name}: rows of {', '.join(robot.view_names)})", value, (None, 2 * robot.nq))


def steps(value: object, name: str = "steps") -> int:
    """Steps to simulate: 1..MAX_STEPS."""
    return integer(name, value, 1, MAX_STEPS)


def t_max(value: object) -> float:
    """The time limit of a simulation [s]: > 0, inf for none."""
    return number("t_max [s]", value, 0.0, lo_open=True, infinite=True)


def view_options(speed: object, strobe: object, side_by_side: object) -> tuple[float, int, float]:
    """The viewer's animation speed (0.01..100 x real time), still poses (0..MAX_STROBE) and the
    spacing of several walks [m] (0..100)."""
    return (
        number("speed (x real time)", speed, 0.01, 100.0),
        integer("strobe (still poses)", strobe, 0, MAX_STROBE),
        number("side_by_side [m]", side_by_side, 0.0, 100.0),
    )


def output_file(path: object, suffix: str, name: str = "output", force: bool = True) -> Path:
    """Where a file will be written, checked before any work: the real name (``suffix`` added when
    missing, as numpy's savez does), in a folder that exists, not a folder itself, and not an
    existing file unless ``force``."""
    from pathlib import Path

    if not isinstance(path, (str, Path)) or not str(path):
        raise PinbipedError(f"{name} must be a file path, got {_shown(path)}")
    p = Path(path)
    if p.suffix != suffix:
        p = p.with_name(p.name + suffix)
    if p.is_dir():
        raise PinbipedError(f"{name} {p} is a folder; give a file name" + (f" ending in {suffix}" if suffix else ""))
    if not p.parent.is_dir():
        raise PinbipedError(f"{name} {p}: folder {p.parent} does not exist (it is not created)")
    if p.exists() and not force:
        raise PinbipedError(f"{name} {p} exists; use --force to overwrite it")
    return p


def output_folder(path: object, name: str = "output folder") -> Path:
    """A folder to write into: an existing folder, or a new one in an existing folder (not a file)."""
    from pathlib import Path

    if not isinstance(path, (str, Path)) or not str(path):
        raise PinbipedError(f"{name} must be a folder path, got {_shown(path)}")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise PinbipedError(f"{name} {p} is a file, not a folder")
    if not p.exists() and not p.parent.is_dir():
        raise PinbipedError(f"{name} {p}: its parent folder {p.parent} does not exist")
    return p


def walk(robot: Biped, traj, name: str = "trajectory"):
    """A recorded walk that fits this robot: q, v, tau of nq columns, one row per time, finite
    values, times non-decreasing, stance contacts among the robot's."""
    import numpy as np

    nq, n = robot.nq, len(traj.t)
    t = np.asarray(traj.t)
    if t.ndim != 1 or n == 0 or t.dtype.kind not in "iuf" or not np.isfinite(t).all() or np.any(np.diff(t) < 0):
        raise PinbipedError(f"{name}: its times t must be finite, non-decreasing and at least one, got shape {t.shape}")
    for key in ("q", "v", "tau"):
        a = np.asarray(getattr(traj, key))
        if a.ndim != 2 or a.shape[0] != n or a.shape[1] != nq:
            raise PinbipedError(
                f"{name}: {key} has shape {a.shape}, {robot.name} needs ({n}, {nq}) (a walk of another robot? give its --robot)"
            )
        if a.dtype.kind not in "iuf" or not np.isfinite(a).all():
            raise PinbipedError(f"{name}: {key} has non-finite values")
    for key in ("contact", "step", "stance_x"):
        a = np.asarray(getattr(traj, key))
        if a.shape != (n,) or a.dtype.kind not in "iuf" or not np.isfinite(a).all():
            raise PinbipedError(f"{name}: {key} must hold {n} finite numbers, got shape {a.shape}")
    c = np.asarray(traj.contact)
    bad = c[(c < 0) | (c >= len(robot.contacts)) | (c != np.round(c))]
    if bad.size:
        names = ", ".join(x.name for x in robot.contacts)
        last = len(robot.contacts) - 1
        raise PinbipedError(f"{name}: stance contact index {bad[0]:g} out of range for {robot.name} (0..{last}: {names})")
    return traj


def friction(value: object, name: str = "mu (friction coefficient)") -> float:
    """A friction coefficient: a finite number > 0."""
    return number(name, value, 0.0, lo_open=True)


# ---------------------------------------------------------------------- argument rules
# ``checked(name=rule, ...)`` runs each named argument through its rule where a public function is
# entered. A rule is ``rule(value, name, arguments)``: ``arguments`` holds the call's arguments
# already checked (a contact or a joint vector is checked against the call's ``biped``), and the
# rule returns the value in its working type or raises one PinbipedError naming the argument.


def checked(**rules):
    """Decorator: the call's named arguments pass their rules first (an argument left at its
    default is not checked). Python's own TypeError for a wrong number of arguments stays."""
    import functools
    import inspect

    def wrap(f):
        sig = inspect.signature(f)
        unknown = set(rules) - set(sig.parameters)
        if unknown:
            raise TypeError(f"{f.__qualname__} has no argument {', '.join(sorted(unknown))}")

        positional = [n for n, q in sig.parameters.items() if q.kind in (q.POSITIONAL_ONLY, q.POSITIONAL_OR_KEYWORD)]
        slots = [(name, positional.index(name) if name in positional else None, rule) for name, rule in rules.items()]

        @functools.wraps(f)  # no inspect.Signature.bind per call: these sit on per-event paths (a touchdown's relabel)
        def call(*args, **kwargs):
            args = list(args)
            arguments = dict(zip(positional, args), **kwargs)  # what the rules see, checked ones replaced as they go
            for name, i, rule in slots:
                if i is not None and i < len(args):
                    args[i] = arguments[name] = rule(args[i], name, arguments)
                elif name in kwargs:
                    kwargs[name] = arguments[name] = rule(kwargs[name], name, arguments)
            return f(*args, **kwargs)

        return call

    return wrap


def _robot(arguments) -> Biped:
    robot = arguments.get("biped", arguments.get("self"))
    return robot if hasattr(robot, "contacts") else getattr(robot, "biped", robot)


def real(lo: float | None = None, hi: float | None = None, **bounds):
    """Rule: a finite real number in the bounds (``number``'s keywords)."""
    return lambda value, name, arguments=None: number(name, value, lo, hi, **bounds)


def whole(lo: int, hi: int | None = None):
    """Rule: a whole number in lo..hi."""
    return lambda value, name, arguments=None: integer(name, value, lo, hi)


def one_of(*choices):
    """Rule: one of the given strings."""
    return lambda value, name, arguments=None: choice(name, value, choices)


def flag(value, name, arguments=None) -> bool:
    """Rule: True or False."""
    if not isinstance(value, bool):
        raise PinbipedError(f"{name} must be True or False, got {_shown(value)}")
    return value


def text(value, name, arguments=None) -> str:
    """Rule: a string (a title, a label)."""
    if not isinstance(value, str):
        raise PinbipedError(f"{name} must be text, got {_shown(value)}")
    return value


def path(value, name, arguments=None):
    """Rule: a file or folder name (text or a Path, not empty)."""
    from pathlib import Path

    if isinstance(value, bytes) or not isinstance(value, (str, Path)) or not str(value):
        raise PinbipedError(f"{name} must be a file or folder path, got {_shown(value)}")
    return Path(value)


def robot_name(value, name, arguments=None):
    """Rule: a bundled robot's name or a URDF's path (text or a Path, not empty), as given."""
    path(value, name)
    return value


def function(hint: str):
    """Rule: a function (``hint`` says which)."""

    def rule(value, name, arguments=None):
        if not callable(value):
            raise PinbipedError(f"{name} must be a function {hint}, got {type(value).__name__}")
        return value

    return rule


def optional(rule):
    """Rule: None, or what ``rule`` accepts."""
    return lambda value, name, arguments=None: None if value is None else rule(value, name, arguments)


def instance(kind: type | tuple[type, ...], hint: str):
    """Rule: an instance of ``kind`` (``hint`` says how one is made)."""

    def rule(value, name, arguments=None):
        if not isinstance(value, kind):
            raise PinbipedError(f"{name} must be {hint}, got {type(value).__name__}")
        return value

    return rule


def contact_of(value, name, arguments):
    """Rule: a stance contact (name or index) of the call's robot."""
    robot = _robot(arguments)
    if type(value) is int and 0 <= value < len(robot.contacts):  # the usual case, at once
        return value
    return contact(robot, value, name)


def joint_vector(value, name, arguments):
    """Rule: nq finite numbers of the call's robot [rad, rad/s or N m]."""
    import numpy as np

    robot = _robot(arguments)
    if type(value) is np.ndarray and value.shape == (robot.nq,) and value.dtype == np.float64 and np.isfinite(value).all():
        return value  # the usual case, at once (no copy)
    return array(f"{name} ({robot.name}: {robot.nq} joints)", value, (robot.nq,))


def trajectory(value, name, arguments):
    """Rule: a Trajectory that fits the call's robot (``walk``)."""
    from .trajectory import Trajectory

    if not isinstance(value, Trajectory):
        raise PinbipedError(f"{name} must be a pinbiped Trajectory (from simulate or Trajectory.load), got {type(value).__name__}")
    robot = _robot(arguments)
    return walk(robot, value, name) if hasattr(robot, "contacts") else value


def walks(value, name, arguments=None) -> list:
    """Rule: a non-empty list of (Biped, Trajectory) pairs, each walk fitting its robot."""
    if not isinstance(value, (list, tuple)) or not value:
        raise PinbipedError(f"{name} must be a non-empty list of (Biped, Trajectory) pairs, got {_shown(value)}")
    out = []
    for k, pair in enumerate(value):
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise PinbipedError(f"{name}[{k}] must be a (Biped, Trajectory) pair, got {_shown(pair)}")
        robot = biped(pair[0], f"{name}[{k}][0]")
        out.append((robot, trajectory(pair[1], f"{name}[{k}][1]", {"biped": robot})))
    return out


def matplotlib_figure(value, name, arguments=None):
    """Rule: a matplotlib Figure (``pinbiped.viz.plots.figure()``)."""
    from matplotlib.figure import Figure

    return instance(Figure, "a matplotlib Figure (pinbiped.viz.plots.figure())")(value, name)


def matplotlib_axes(value, name, arguments=None):
    """Rule: a matplotlib Axes (``figure().add_subplot()``)."""
    from matplotlib.axes import Axes

    return instance(Axes, "a matplotlib Axes (pinbiped.viz.plots.figure().add_subplot())")(value, name)


def visualizer(value, name, arguments=None):
    """Rule: a meshcat Visualizer (``pinbiped.viz.scene.recording_visualizer()``)."""
    from meshcat.visualizer import Visualizer  # the class where it is defined (``meshcat.Visualizer`` may be wrapped)

    return instance(Visualizer, "a meshcat Visualizer (pinbiped.viz.scene.recording_visualizer())")(value, name)


def view_state(value, name, arguments):
    """Rule: a state of the call's robot in paper coordinates, 2 nq finite numbers [rad, rad/s]."""
    return state(_robot(arguments), value, name)


def curve(value, name, arguments=None):
    """Rule: a 1-D array of finite real numbers (empty: a curve with no point yet)."""
    import numpy as np

    if isinstance(value, (list, tuple, np.ndarray)) and len(value) == 0:
        return np.zeros(0)
    return array(name, value, (None,))
