"""The compiled hybrid core ``pinbiped._core`` (C++ on Pinocchio's API) and the one place that decides
whether a walk runs there.

``simulate_batch`` asks ``compiled_walk`` first: when the extension is importable and built against
the running Pinocchio, the controller has a compiled form (``Controller.compiled``; passive walking
is one), the robot has no lockable joints and no dynamics is injected, the walk runs in C++ (threads
across robots) and comes back as the same ``Trajectory`` records the Python engine makes; otherwise
None, and the Python engine (the reference implementation) runs. ``SimOptions.engine`` forces either.
Without the extension (a setuptools editable install, a Pinocchio other than the build's) pinbiped
works the same on the Python path, with a one-line warning for a version mismatch.
"""

from __future__ import annotations

import os
import warnings
import weakref
from functools import cache
from itertools import accumulate
from pathlib import Path

import numpy as np

from .errors import PinbipedError
from .status import Status
from .trajectory import Event, Trajectory

_STATUS = (Status.OK, Status.FELL, Status.INVALID_IMPACT, Status.ERROR)
# The flow's forward dynamics per robot (src/core/robot.hpp's Dynamics): CRBA + Cholesky (local
# convention) for small models, ABA (world convention) from ABA_FROM_NV joints on, where
# benchmarks/bench_dynamics.py measured it cheaper (Digit's nv = 9: 2.64 against 3.02 us; every
# model of nv <= 7 the other way, e.g. the compass 0.54 against 0.61 us).
DYNAMICS_CRBA_LOCAL, DYNAMICS_ABA_WORLD = 0, 3
ABA_FROM_NV = 9


@cache
def extension():
    """The ``pinbiped._core`` module, or None when it is not built or was built for another Pinocchio."""
    import pinocchio  # registers the converters of pinocchio.Model that _core's functions take

    try:
        from . import _core
    except ImportError:
        _core = _installed_core()
        if _core is None:
            return None
    if _core.pinocchio_version != pinocchio.__version__:
        warnings.warn(
            f"pinbiped._core was built against Pinocchio {_core.pinocchio_version}, running {pinocchio.__version__}: using the Python path",
            RuntimeWarning,
            stacklevel=2,
        )
        return None
    return _core


def _installed_core():
    """From a source checkout (pinbiped imported from the repository), the installed build's _core."""
    import importlib.machinery
    import importlib.util
    import sys
    from pathlib import Path

    here = Path(__file__).resolve().parent
    for entry in sys.path:
        folder = Path(entry or ".").resolve() / "pinbiped"
        if folder == here or not folder.is_dir():
            continue
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            path = folder / f"_core{suffix}"
            if path.is_file():
                spec = importlib.util.spec_from_file_location("pinbiped._core", path)
                module = importlib.util.module_from_spec(spec)
                spec.loader.exec_module(module)
                sys.modules["pinbiped._core"] = module
                return module
    return None


@cache
def _cores() -> int:
    """Threads a batch is spread over: the machine's cores, read once (``os.cpu_count`` costs
    tens of microseconds, and an ILC trial asks for it)."""
    return os.cpu_count() or 1


def available() -> bool:
    """Whether the compiled core can run here."""
    return extension() is not None


# ------------------------------------------------------------------ packing
_robots: dict[int, object] = {}


def _robot(biped):
    """The biped packed for the core (once per Biped object)."""
    key = id(biped)
    r = _robots.get(key)
    if r is not None:
        return r
    core = extension()
    r = core.Robot()
    for cm in biped.contacts:
        pts = cm.points
        r.add_contact(
            cm.model,
            cm.ext_model,
            pts.P,
            pts.c,
            pts.A,
            pts.B,
            cm.link_P,
            cm.link_c,
            cm.joint_D,
            cm.view_P,
            cm.view_c,
            np.asarray(cm.actuated, dtype=float),
            list(cm.others),
            [cm.ext_frame[name] for name in biped.spec.contacts],
        )
    r.set_dynamics(DYNAMICS_ABA_WORLD if biped.nq >= ABA_FROM_NV else DYNAMICS_CRBA_LOCAL)
    g = biped.spec.guard
    r.set_guard(g.min_step_length, g.min_step_time, g.max_step_time, g.fall_height, g.behind == "fall", g.fall_frame is not None)
    _robots[key] = r
    weakref.finalize(biped, _robots.pop, key, None)
    return r


@cache
def _tableau(method: str):
    from .integrate import RK4, _adaptive, _dop853

    core = extension()
    if method == "rk4":
        return core.rk4_tableau(RK4.A, RK4.b, RK4.c)
    m, D = _adaptive(), _dop853()
    extra = (np.asarray(D.A_EXTRA, float), np.asarray(D.C_EXTRA, float), np.asarray(D.D, float))
    return core.dop853_tableau(m.A, m.b, m.c, m.e5, m.e3, *extra)


# ------------------------------------------------------------------ the dispatch
def compiled_walk(
    biped, controller, X, contact, steps: int, t_max: float, options, dynamics, progress=None, threads: int | None = None, evaluations=None
) -> list[Trajectory] | None:
    """The walks of robots at pinned states X (2n, B) on stance contacts ``contact`` (B,) run by the
    compiled core, or None when they must run on the Python path (see the module's docstring).
    ``threads``: how many (default: the cores); ``evaluations``: a list that gets each walk's
    count of dynamics evaluations (the benchmarks' floor)."""
    law, why = _law(biped, controller, dynamics) if options.engine != "python" else (None, "engine = 'python'")
    if why is not None:
        if options.engine == "compiled":
            raise PinbipedError(f"SimOptions(engine='compiled') cannot run this walk: {why}")
        return None
    core = extension()
    threads = min(threads or _cores(), X.shape[1])
    S, E, info, whys = core.walk(
        _robot(biped),
        _tableau(options.method),
        law,
        np.asarray(X, dtype=float),
        [int(c) for c in contact],
        bool(options.record),
        float(options.dt),
        float(options.rtol),
        float(options.atol),
        float(options.max_step),
        float(t_max),
        int(steps),
        int(threads),
    )
    n = biped.nq
    S = np.asarray(S).reshape(3 * n + 4, -1).T  # rows: every robot's samples, robot by robot
    E = np.asarray(E).reshape(8 * n + 10, -1).T  # (eigenpy gives a one-column matrix as a vector)
    info = np.asarray(info).reshape(-1, 8)
    law_why = dict(whys)
    urdf, meta = str(Path(biped.urdf_path).resolve()), {**options.as_meta(), "urdf": biped.urdf_path}
    s_end, e_end = np.cumsum(info[:, 6]).astype(int).tolist(), np.cumsum(info[:, 7]).astype(int).tolist()
    trs = []
    for b, row in enumerate(info.tolist()):
        S_b, E_b = S[s_end[b] - int(row[6]) : s_end[b]], E[e_end[b] - int(row[7]) : e_end[b]]
        trs.append(_trajectory(biped, steps, t_max, S_b, E_b, row, law_why.get(b, ""), urdf, meta))
    if evaluations is not None:
        evaluations.extend(int(e) for e in info[:, 5])
    if controller is not None:  # the compiled law kept its own memory; the controller hears of each touchdown too
        for b, tr in enumerate(trs):
            for event in tr.events:
                controller.on_impact(b, event)
    if progress is not None:
        progress.update(sum(t.n_steps for t in trs))
    return trs


def _law(biped, controller, dynamics):
    """(the compiled law or None for passive, None) or (None, why the walk cannot run compiled)."""
    if extension() is None:
        return None, "pinbiped._core is not available (not built, or built for another Pinocchio)"
    if dynamics is not None:
        return None, "an injected dynamics runs on the Python path"
    if biped.locks is not None:
        return None, f"{biped.name} has lockable joints (knee lock and joint stops run on the Python path)"
    if controller is None:
        return None, None
    law = controller.compiled(biped)
    if law is None:
        return None, f"{type(controller).__name__} has no compiled form"
    return law, None


# ------------------------------------------------------------------ compiled laws and the ILC plant
def vpdw_law(rows: np.ndarray, B: list, cH: list, cH0: list, Mg: float):
    """Asano–Luo's VPDW law compiled (``controllers/vpdw.py`` builds the rows: theta_h, t_set, kp,
    kd, phi, zeta, min_rate, E0, coupled, a5, a4, a3, a0 per robot; B, cH, cH0 per contact)."""
    return extension().vpdw_law(np.asarray(rows, dtype=float), list(B), list(cH), [float(c) for c in cH0], float(Mg))


def dgf_table(table: np.ndarray, h: float):
    """The double generating functions' Hermite tables (``GeneratingFunctions._table``: matrix,
    interval, coefficient, n, n) packed once for compiled DGF laws; h: grid spacing [s]."""
    table = np.ascontiguousarray(table, dtype=float)
    return extension().dgf_table(table.ravel(), int(table.shape[1]), int(table.shape[3]), float(h))


def dgf_max_state() -> int:
    """The largest paper-coordinate state (2 nq) the compiled DGF kernel takes."""
    return int(extension().dgf_max_state)


def dgf_law(table, RinvBt_T, T, X0, XF, D, lands, kp, kd, u_eq, S: list, landing_accel: float, replan: bool, windows):
    """Hao et al.'s tracker compiled (``controllers/dgf.py`` builds the arguments): the packed
    ``dgf_table``, u_ref = -(λ @ RinvBt_T); per planned step (columns) its time T [s], boundary
    states X0, XF, landing direction D and whether it lands; gains kp, kd and u_eq per input; S per
    contact (joint torques = S u); the touchdown window of each step [s]."""
    f = np.asarray
    return extension().dgf_law(
        table,
        f(RinvBt_T, dtype=float),
        f(T, dtype=float),
        f(X0, dtype=float),
        f(XF, dtype=float),
        f(D, dtype=float),
        f(lands, dtype=float),
        f(kp, dtype=float),
        f(kd, dtype=float),
        f(u_eq, dtype=float),
        [f(s, dtype=float) for s in S],
        float(landing_accel),
        bool(replan),
        f(windows, dtype=float),
    )


def plant_trials(
    biped,
    contact: int,
    X0: np.ndarray,
    ubars: list[np.ndarray],
    view_inverse: tuple[np.ndarray, np.ndarray],
    kp_c: np.ndarray,
    K: np.ndarray,
    t1: float,
    sub: int,
    max_sub: int,
    single: bool,
    decay: float,
    stride: int,
) -> tuple[int, list]:
    """The ILC plant's trials compiled (``controllers/ilc_plant.PDPlant``): RK4 under the PD law
    τ = Pᵀ(ū(t) - K_P c) - K x from view states X0 (2n, B) [rad, rad/s], pinned by
    ``view_inverse`` (P⁻¹, d): q = P⁻¹ θ + d, with inputs ``ubars`` (N+1, n) [N m] (``kp_c`` = K_P c)
    over [0, t1] [s], ``sub`` RK4 steps per sample doubled up to ``max_sub`` until RK4 damps the
    loop's fast modes along the first trial (|R(hλ)| <= ``decay``, M frozen every ``stride``
    samples); ``single``: the one-trial blow-up test. (sub, per trial (y, ẏ, toe, fall, y⁺, ẏ⁺,
    step, liftoff, valid, finite)): the view at the samples, the swing contact's and the fall
    frame's heights (None without one), the other contact's touchdown at t1 (None after a blow-up).
    The trials run on threads across the batch; a core the batch leaves idle checks the first
    trial's modes while it runs."""
    Pinv, d = view_inverse
    return extension().plant_trials(
        _robot(biped),
        int(contact),
        np.asarray(X0, dtype=float),
        [np.asarray(u, dtype=float) for u in ubars],
        Pinv,
        d,
        kp_c,
        K,
        float(t1),
        int(sub),
        int(max_sub),
        bool(single),
        float(decay),
        int(stride),
        _cores(),
    )


# ------------------------------------------------------------------ records
def _reason(biped, steps, t_max, why: int, a: float, b: float, c: float, law_why: str) -> str:
    g = biped.spec.guard
    if why == 0:
        return f"completed {steps} steps"
    if why == 1:
        return f"reached t_max = {t_max} s"
    if why == 2:
        return law_why or f"state became non-finite at t = {a:.6g} s"
    if why == 3:
        return f"step size underflow at t = {a:.6g} s (stiff or non-finite dynamics)"
    if why == 4:
        who = biped.spec.contacts[int(a)]
        hint = " (spec guard.behind = 'ignore' lets a swing foot scuff through)"
        return f"{who} hit the ground behind the stance point at t = {b:.4f} s{hint}"
    if why == 5:
        from .impact import LIFTOFF_TOL

        reasons = []
        if b < -LIFTOFF_TOL:
            reasons.append(f"old stance point would move into the ground ({b:.3g} m/s)")
        if c <= 0:
            reasons.append(f"impulse pulls the foot down (Λz = {c:.3g} N s)")
        return f"invalid impact at t = {a:.4f} s: {'; '.join(reasons)}"
    if why == 6:
        return f"{g.fall_frame} fell below {g.fall_height} m at t = {b:.4f} s"
    return f"no touchdown within {g.max_step_time} s of step {int(a)}"


def _trajectory(biped, steps, t_max, S, E, row, law_why: str, urdf: str, meta: dict) -> Trajectory:
    """The record of one compiled walk from its rows of the batch's samples S and events E and its
    row of ``info`` (status, why, three values, ...): the samples' columns, and the events, each
    event's arrays rows of this walk's own blocks (sliced once per walk, not per event); ``urdf``:
    the URDF's absolute path and ``meta`` the options' record, made once per batch."""
    status, why, a, b, c = int(row[0]), int(row[1]), row[2], row[3], row[4]
    n = biped.nq
    events = ()
    if len(E):
        E = E.copy()  # this walk's own array: its events' rows are views of it, not of the batch's
        starts = list(accumulate((4, n, n, n, n, 2 * n, 2 * n, 2)))  # q_pre, v_pre, q_post, v_post, x_pre, x_post, impulse
        blocks = [E[:, i:j] for i, j in zip(starts[:-1], starts[1:])]
        k = starts[-1]
        events = tuple(
            Event(h[0], int(h[1]), int(h[2]), int(h[3]), *parts, *x)
            for h, x, parts in zip(E[:, :4].tolist(), E[:, k : k + 4].tolist(), zip(*blocks))
        )
    return Trajectory(
        biped,
        biped.slope,
        S[:, 0].copy(),
        S[:, 1 : 1 + n].copy(),
        S[:, 1 + n : 1 + 2 * n].copy(),
        S[:, 1 + 2 * n : 1 + 3 * n].copy(),
        S[:, 1 + 3 * n].astype(int),
        S[:, 2 + 3 * n].astype(int),
        S[:, 3 + 3 * n].copy(),
        events,
        _STATUS[status],
        _reason(biped, steps, t_max, why, a, b, c, law_why),
        dict(meta),
        urdf=urdf,
    )
