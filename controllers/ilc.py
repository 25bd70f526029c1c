"""Satoh & Fujimoto: optimal gait learning by iterative learning control with variational symmetry
and recursive-least-squares estimation of the impact map.

The learner treats the robot as a black box (``PDPlant``: experiments in, recorded signals out).
Each learning update needs the gradient of Γ(ū) = Γ̂(ū, Σ̄(ū)) (Eq. 24); its adjoint part comes from
experiments alone by variational symmetry (Eqs. 2, 5):

- 3-step law (Eqs. 33-35): run ψ, the time-reversed trajectory, from (y(t1), -ẏ(t1)); run it
  again with ε R(∂_yΓ̂) added; R of the output difference over ε is the adjoint output.
- 2-step law (Eqs. 37-38): use the trajectory itself as ψ (exact for symmetric trajectories,
  Remark 2), one experiment fewer.

The reference y_d near t1 (Eqs. 16, 32) needs ẏ_d⁻ = g_Π(y_t0, ẏ_t0), the pre-impact velocity that
the robot's impact maps to the initial velocity; RLS (Eqs. 29-31) estimates it and the Jacobian of
g_Π from each forward trial's recorded (ẏ(t1), state after the touchdown). The model's impact map
is used only to report the estimation error (Fig. 5).

Readings that differ from the print (evidence in examples/kneed_ilc.py and the tests):
- ψ's input. Eq. 26 prints w̄ = K_P R(y) - K_D R(ẏ). For the closed loop M q̈ + … = -K_P q - K_D q̇ + ū
  to retrace q(t1 - t) it needs w̄ = R(ū) - 2 K_D R(ẏ) (the plant is time-reversible, the damping
  is not); that is the default (``reverse_input="printed"`` gives Eq. 26).
- Step size. K is adapted (``step_control``): a trial that raises the cost, falls or blows up is
  rejected and K halved; an accepted one grows K by ``grow`` up to ``K_max``. With the printed fixed
  K = 5 and ε = 1 the 2-step law oscillates.
- ε is scaled so that the probing input ε R(∂_yΓ̂) stays within ``probe`` [N m] (ε = 1 on a fallen
  first trial injects tens of N m and the difference quotient is far from linear).
"""

from __future__ import annotations

import enum
import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import scipy.linalg

from pinbiped import Biped, PinbipedError
from pinbiped import validate as check
from pinbiped.metrics import contact_metrics

from .ilc_checkpoint import check_arrays, read_checkpoint, write_checkpoint
from .ilc_cost import Cost, CostWeights, penalty, penalty_slope, reverse
from .ilc_plant import Experiment, PDPlant
from .rls import RLS

LAWS = ("2step", "3step")
REVERSE_INPUTS = ("derived", "printed")
OPTIMIZERS = ("steepest", "lbfgs", "terminal", "lm", "broyden")
REFERENCES = ("eq31", "anchored")
MEASURED = ("lm", "broyden")  # the optimizers on the measured-periodicity residual


MAX_ITERATIONS = 1_000_000  # an update budget beyond this is refused: the paper's run is 5000 (about a minute here)


class LearnStatus(enum.StrEnum):
    """How a learning run stands or ended (the learner's own vocabulary; a trial's is
    ``pinbiped.Status``). String-valued, so JSON and checkpoints hold the plain names.

    RUNNING: iterating; CONVERGED: a walking gait reached (``goal``), or the cost stopped falling;
    DONE: the iteration budget used; STALLED: no step down to K_min lowers the cost; DIVERGED: with a
    fixed K the cost rose ``patience`` iterations in a row; FELL / NAN: the accepted trial fell or
    blew up (the best iterate is kept); INTERRUPTED: Ctrl-C (a checkpoint resumes it).
    """

    RUNNING = "running"
    CONVERGED = "converged"
    DONE = "done"
    STALLED = "stalled"
    DIVERGED = "diverged"
    FELL = "fell"
    NAN = "nan"
    INTERRUPTED = "interrupted"


PAPER_X0 = (0.0, -0.12, 0.12, -0.12, -0.12, 0.0, 2.5, 0.1, 4.5, -2.5)  # Eq. 39


MAX_T1 = 10.0  # [s] the longest step time a learner runs (a walking step takes about a second)


def _check_t1(t1) -> float:
    if isinstance(t1, bool) or not isinstance(t1, (int, float)) or not 0 < t1 <= MAX_T1:
        raise PinbipedError(f"t1 must be a step time in (0, {MAX_T1:g}] s, got {t1!r}")
    return float(t1)


@dataclass(frozen=True)
class ILCSettings:
    """Everything a learning run depends on (a checkpoint stores it and refuses another).

    kp, kd: PD gains per view angle [N m/rad], [N m s/rad] (Eq. 13). t1: step time [s] (t0 = 0; at most ``MAX_T1``).
    samples: RK4 steps on [t0, t1]. x0: initial view state (θ [rad], θ̇ [rad/s]); None: the
    spec's [initial] x0. weights: Eq. 21. rho, alpha:
    RLS forgetting and regularisation. K: initial step [N² m² s/...] (a scalar times I). eps: ε.
    probe: bound on |ε R(∂_yΓ̂)| [N m] (None: no bound). law: '2step' | '3step'.
    reverse_input: 'derived' | 'printed' (see the module note). step_control: adapt K (else fixed
    K, the paper's). grow, K_max, K_min: step adaptation. patience: with a fixed K, this many
    consecutive cost increases end the run ('diverged'). optimizer: 'steepest' (Eq. 7 with K_(i) =
    K I) or 'lbfgs' (K_(i) from limited-memory BFGS, ``memory`` pairs). smooth: length ℓ [s] of the
    (I - ℓ² d²/dt²)⁻¹ preconditioner (0: none). excite: amplitude [N m] of one extra trial per
    iteration with a random ramp added to ū, whose data feeds the RLS only (persistent excitation:
    successive iterates alone span too few directions to identify ∂g_Π).

    optimizers 'lm' and 'broyden' change the periodic term of Eq. 21 to the measured one,
    ½ lam_x (|y⁺ - y_t0|² + rate_time² |ẏ⁺ - ẏ_t0|²) on the state after the touchdown of each trial
    (lam_x [1/rad²], rate_time [s]), keeps the clearance and input integrals, and minimises that by
    Levenberg-Marquardt over ū in a basis of ``basis`` + 1 hat functions per angle ('lm': with the
    Jacobian from ``fd_step`` [N m] perturbed experiments, one batch per iteration). It stops
    'converged' when three accepted steps in a row lower the cost by less than ``tol`` (relative),
    or no damping finds a lower cost. No estimate enters that cost, so it decreases monotonically;
    the RLS still learns g_Π from the trials (Fig. 5) but the learner does not need it. With
    ``learn_rates`` the initial rates ẏ_t0 are learned with ū (x0's are the first guess) and the
    toe is kept above the ground over the whole step (λ_h ∫ min(0, h)² dt) and made to come down at
    ``touchdown_rate`` [m/s] or faster at t1 (weighted as a rate of the periodic term, per m/s as
    per rad/s: ½ lam_x rate_time² max(0, ḣ(t1) + touchdown_rate)²), and the old stance made to lift
    off at ``liftoff_rate`` [m/s] or faster just after it (weighted alike), and the ground kept
    pushing on the stance foot with at least ``normal_force`` × m g (``lam_normal`` ∫ min(0, R_z/mg -
    that)² dt on every other sample: a pinned model would otherwise pull on the ground). With
    ``limits`` (a user's robot: the CLI sets it when the learner starts from the robot's powered
    gait) the walk is also kept within what the robot can do, with the same weight on the same
    samples: friction ratio |R_x| <= ``mu`` R_z, the ZMP of the ankle torque on the sole (the spec's
    [soles], else half the leg's length centred on a point foot), and each joint's torque within
    the URDF's effort limit; without it friction and the ZMP are not constrained, as in the papers,
    and reported. These terms are the 'contact' part of the cost. With Eq. 39's rates held the
    periodic gaits found touch down with the swing toe rising, out of the ground (README).

    optimizer 'terminal' is §5's learner given the terminal state: Eq. 21 under Eq. 32's estimated
    reference plus ½ lam_x (|y(t1) - y_d⁻|² + rate_time² |ẏ(t1) - ỹ_d⁻|²) at t1 before the
    touchdown; per iteration the law's gradient (Eqs. 33-38), the terminal-state adjoint (ψ
    perturbed in each initial coordinate, ``ILCLearner.terminal_directions``), ``fd_step`` [N m]
    forward trials along these 2n + 1 directions, and a damped Gauss-Newton step in their span; it
    stops ('converged') when |x(t1)⁺ - x(t0)| <= ``goal``. reference: 'eq31' (Φ at x_ref, as
    printed) or 'anchored' (the RLS model expanded about the last accepted trial's measured pair).

    optimizer 'broyden' (the default) minimises the same measured cost with the same damped
    Gauss-Newton step, but estimates the residual's Jacobian recursively from the trials already
    run instead of probing it every iteration: forward differences once (B + 1 trials), then a
    Broyden secant update from every trial (accepted or not) and, for the rows that are functions of
    y alone (clearance, toe above the ground), the adjoint Broyden update from the 3-step law's
    variational-symmetry adjoint (2 trials; ``adjoint_rows``). The probes are repeated only when
    ``refresh_after`` steps in a row fail or the decrease stalls on an old estimate. Both measured
    optimizers stop ('converged') at the first accepted trial that walks: periodic to ``goal``
    (|x(t1)⁺ - x(t0)|, 0: run to convergence), toe descending at t1, the old stance lifting off,
    and where λ_h > 0 the toe at 0.8 h_d or higher at mid-step and above the ground through the
    step (``ILCLearner.walking``). Every experiment counts as a trial (probes, adjoint, rejected
    steps, RLS excitation).
    """

    kp: tuple[float, ...]
    kd: tuple[float, ...]
    t1: float
    samples: int
    weights: CostWeights
    x0: tuple[float, ...] | None = None
    rho: float = 0.999
    alpha: float = 2.0
    K: float = 5.0
    eps: float = 1.0
    probe: float | None = 1.0
    law: str = "3step"
    reverse_input: str = "derived"
    step_control: bool = True
    grow: float = 1.25
    K_max: float = 1e4
    K_min: float = 1e-6
    patience: int = 20
    optimizer: str = "steepest"
    excite: float = 0.0
    smooth: float = 0.0
    memory: int = 10
    basis: int = 8
    lam_x: float = 100.0
    rate_time: float = 0.1
    fd_step: float = 1e-5
    tol: float = 1e-4
    learn_rates: bool = True
    touchdown_rate: float = 0.05
    liftoff_rate: float = 0.01
    normal_force: float = 0.1
    lam_normal: float = 1e4
    limits: bool = False
    mu: float = 1.0
    refresh_after: int = 2
    adjoint_rows: bool = True
    goal: float = 1e-4
    reference: str = "eq31"

    def __post_init__(self):
        """Every field checked (one PinbipedError naming it) and held in its working type."""

        def keep(name, value):
            object.__setattr__(self, name, value)

        for name, choices in (("law", LAWS), ("optimizer", OPTIMIZERS), ("reference", REFERENCES), ("reverse_input", REVERSE_INPUTS)):
            check.choice(name, getattr(self, name), list(choices))
        for name in ("step_control", "learn_rates", "limits", "adjoint_rows"):
            check.flag(getattr(self, name), name)
        keep("t1", _check_t1(self.t1))
        keep("samples", check.integer("samples (RK4 samples of a trial)", self.samples, 2, 1_000_000))
        keep("basis", check.integer("basis (intervals of the input basis)", self.basis, 1, 10_000))
        for name in ("patience", "memory", "refresh_after"):
            keep(name, check.integer(name, getattr(self, name), 1, 1_000_000))
        for name in ("kp", "kd"):
            keep(name, tuple(check.array(f"{name} (one gain per joint)", getattr(self, name), (None,)).tolist()))
            if min(getattr(self, name)) < 0:
                raise PinbipedError(f"{name} must hold gains >= 0, got {getattr(self, name)}")
        if self.x0 is not None:
            keep("x0", tuple(check.array("x0 (the learning's start, paper coordinates)", self.x0, (None,)).tolist()))
        if not isinstance(self.weights, CostWeights):
            raise PinbipedError(f"weights must be a CostWeights, got {type(self.weights).__name__}")
        keep("rho", check.number("rho (RLS forgetting factor)", self.rho, 0.0, 1.0, lo_open=True))
        for name in ("alpha", "K", "eps", "grow", "K_max", "K_min", "lam_x", "rate_time", "fd_step", "tol", "mu"):
            keep(name, check.number(name, getattr(self, name), 0.0, lo_open=True))
        for name in ("excite", "smooth", "touchdown_rate", "liftoff_rate", "normal_force", "lam_normal", "goal"):
            keep(name, check.number(name, getattr(self, name), 0.0))
        if self.probe is not None:
            keep("probe", check.number("probe", self.probe, 0.0, lo_open=True))

    @classmethod
    def paper(cls, **overrides) -> ILCSettings:
        """§5 as printed: gains, weights, filters, RLS, K = 5, ε = 1, the 2-step law, fixed K."""
        base = cls(
            kp=(20.0, 10.0, 10.0, 10.0, 10.0),
            kd=(15.0, 6.0, 6.0, 6.0, 6.0),
            t1=0.8,
            samples=160,
            weights=CostWeights(lam_y=(30.0,) * 5, lam_u=(1e-6,) * 5, lam_h=10.0, h_d=0.05, dt_end=0.08, dt_mid=0.3),
            x0=PAPER_X0,
            law="2step",
            probe=None,
            step_control=False,
        )
        return replace(base, **overrides)

    @classmethod
    @check.checked(biped=check.biped)
    def default(cls, biped: Biped, **overrides) -> ILCSettings:
        """The robust default for ``biped``: the paper's filters, input weight, h_d and RLS; PD gains
        above the upright robot's gravity stiffness (Remark 1; the printed gains are below it, so
        the PD loop alone lets the robot fall); enough RK4 samples for the stiffest closed-loop
        mode. Per angle, with m its effective inertia at x0 (1/(M⁻¹)_ii): K_P = 1.5 × the gravity
        stiffness + min(10, 900 m) (at most 30 rad/s beyond gravity), K_D = max(3, K_P/10) capped
        at damping ratio 2 (4 sqrt(K_P m)) so that a light shank (Bolt's) needs few samples.
        x0: Eq. 39 on the paper's robot (the bundled kneed biped), the spec's [initial] x0
        otherwise. The measured periodic term with Levenberg-Marquardt (``optimizer='lm'``): with
        Eq. 32's estimated reference the adjoint laws do not reach a periodic gait (the estimate of
        ẏ_d⁻ drifts) unless given the terminal state: ``optimizer='terminal'`` (then λ_x = 1e6, probes
        of 0.05 N m, α = 1e-4, the anchored reference and the 3-step law are its defaults).
        λ_h = 1e6: the cubic F is flat near h_d (F² ~ (h - h_d)⁴), so the printed 10 leaves the toe
        low at mid-step. λ_x = 1e3: a smaller weight lets the input term pull the
        cost's minimum away from periodic. A robot whose spec says its swing foot passes through
        the ground (guard.behind = 'ignore': no knees, the compass) cannot clear it at mid-step:
        λ_h = 0 there. For the adjoint optimizers ('steepest', 'lbfgs') the 3-step law,
        Λ_y = 3000, smoothing 0.03 s and excitation 1 N m should be set. The measured outcomes of
        these choices are in the README (section "Satoh & Fujimoto"), kept there only."""
        n = biped.nq
        stiff = gravity_stiffness(biped)
        x0 = overrides.get("x0")
        if x0 is None:
            x0 = PAPER_X0 if biped.name == "kneed_torso" else biped.default_state()[1]
        x0 = check.state(biped, x0, "x0 (the learning's start)")
        m = effective_inertia(biped, np.asarray(x0)[:n])
        kp = 1.5 * np.maximum(0.0, -stiff) + np.minimum(10.0, 900.0 * m)
        kd = np.minimum(np.maximum(3.0, 0.1 * kp), 4.0 * np.sqrt(kp * m))
        t1 = _check_t1(overrides.get("t1", 0.8))
        lam_h = 0.0 if biped.spec.guard.behind == "ignore" else 1e6
        optimizer = overrides.get("optimizer")
        if isinstance(optimizer, str) and optimizer == "terminal":  # the terminal state nearly a constraint, see _iterate_terminal
            terminal = {"lam_x": 1e6, "fd_step": 0.05, "alpha": 1e-4, "reference": "anchored", "law": "3step"}
            overrides = {**terminal, **overrides}
        base = cls(
            kp=tuple(float(k) for k in kp),
            kd=tuple(float(k) for k in kd),
            t1=t1,
            samples=stable_samples(biped, kp, kd, t1, np.asarray(x0)[:n]),
            weights=CostWeights(lam_y=(3e3,) * n, lam_u=(1e-6,) * n, lam_h=lam_h, h_d=0.05, dt_end=0.08, dt_mid=0.3),
            x0=tuple(float(v) for v in x0),
            optimizer="broyden",
            lam_x=1e3,
            smooth=0.03,
        )
        return replace(base, **overrides)

    def to_json(self) -> str:
        """The settings as canonical JSON (for checkpoints)."""
        return json.dumps(asdict(self), sort_keys=True)


@dataclass
class LearnResult:
    """Outcome of a learning run. status: a ``LearnStatus`` (never RUNNING). Histories per accepted
    iteration: cost (total Γ̂), the three terms, ‖ỹ_d⁻ - ẏ_d⁻‖
    [rad/s], the accepted step (K; with lm the damping μ), the trials run so far. best: the
    experiment of the best iterate (its ū is ``best.ubar``). trials: every experiment run (of which
    probe_trials forward-difference Jacobian probes, adjoint_trials variational-symmetry adjoint
    experiments); trials_to_gait: the count when a walking gait (``ILCLearner.walking``) was first
    accepted, None if never."""

    status: LearnStatus
    reason: str
    iterations: int
    trials: int
    seconds: float
    cost_history: list[float]
    term_history: list[dict]
    estimation_error_history: list[float]
    K_history: list[float]
    first: Experiment
    best: Experiment
    dy_minus_estimate: np.ndarray
    dy_minus_true: np.ndarray
    jacobian_estimate: np.ndarray
    jacobian_true: np.ndarray
    metrics: dict = field(default_factory=dict)
    trials_history: list[int] = field(default_factory=list)
    trials_to_gait: int | None = None
    probe_trials: int = 0
    adjoint_trials: int = 0

    def summary(self) -> dict:
        """JSON-ready summary (the CLI's --json)."""
        c = self.cost_history
        return {
            "status": str(self.status),
            "reason": self.reason,
            "cost_history": c,
            "final_cost": c[-1] if c else None,
            "cost_monotone": bool(all(b <= a for a, b in zip(c, c[1:]))),
            "estimation_error_history": self.estimation_error_history,
            "iterations": self.iterations,
            "trials": self.trials,
            "trials_to_gait": self.trials_to_gait,
            "probe_trials": self.probe_trials,
            "adjoint_trials": self.adjoint_trials,
            "trials_history": self.trials_history,
            "seconds": self.seconds,
            **self.metrics,
        }


class ILCLearner:
    """Learns ū for ``biped`` under ``settings``; ``run`` performs iterations, with checkpoints."""

    @check.checked(
        biped=check.biped,
        settings=check.instance(ILCSettings, "an ILCSettings (ILCSettings.default(biped))"),
        contact=check.contact_of,
    )
    def __init__(self, biped: Biped, settings: ILCSettings, contact: int = 0):
        s = settings
        n = biped.nq
        self.biped, self.s = biped, s
        for name in ("kp", "kd"):
            if len(getattr(s, name)) != n:
                raise PinbipedError(
                    f"{name} needs {n} gains for {biped.name}, got {len(getattr(s, name))} "
                    "(the printed §5 settings, --paper, are the kneed biped's: kneed_torso)"
                )
        self.plant = PDPlant(biped, s.kp, s.kd, s.t1, s.samples, contact)
        for name in ("lam_y", "lam_u"):
            if len(getattr(s.weights, name)) != n:
                raise PinbipedError(f"weights.{name} needs {n} entries for {biped.name}, got {len(getattr(s.weights, name))}")
        self.cost = Cost(self.plant.t, s.weights, self.plant.toe_height, self.plant.toe_height_gradient)
        if s.x0 is not None:
            x0 = np.asarray(s.x0, dtype=float)
        else:
            _, x0 = biped.default_state()
        if x0.shape != (2 * n,) or not np.all(np.isfinite(x0)):
            raise PinbipedError(f"x0 needs {2 * n} finite numbers (view angles, then rates), got {np.asarray(s.x0).tolist()}")
        self.x_ref = x0.copy()  # the RLS regressors are taken about the first initial state
        self.y0 = x0[:n]
        self.y_minus = self.plant.pre_impact_angles(self.y0)  # y_d(t1) = C⁻¹ y_t0 (kinematics only)
        self._set_x0(x0)
        self.rls = RLS(n, 2 * n + 1, s.rho, s.alpha)
        self._pairs = ([], []) if s.optimizer == "lbfgs" else None  # L-BFGS (s, y) pairs
        self._prev = None  # (ū, ∇Γ) of the last iteration, for the next pair
        self._rng = np.random.default_rng(0)
        self.step = s.K
        self.ubar = np.zeros((s.samples + 1, n))
        self.K = s.K
        self.iteration = 0
        self.trials = 0
        self.probe_trials = 0  # of which forward-difference Jacobian probes
        self.adjoint_trials = 0  # of which adjoint (variational-symmetry) experiments
        self.trials_to_gait: int | None = None  # trials run when a walking gait was first accepted
        self.rises = 0
        self.cost_history: list[float] = []
        self.term_history: list[dict] = []
        self.est_history: list[float] = []
        self.K_history: list[float] = []
        self.trials_history: list[int] = []
        self.status, self.reason = LearnStatus.RUNNING, ""
        self.current: Experiment | None = None
        self.first: Experiment | None = None
        self.best_cost, self.best_ubar = math.inf, self.ubar
        # the last reference and the last terms, with what they were computed from (by identity)
        self._ref: tuple = (None,) * 5
        self._scored: tuple = (None, None, None)
        if s.optimizer == "terminal":
            self._mu = 1e-2
            self._D = math.sqrt(s.lam_x) * np.concatenate([np.ones(n), np.full(n, s.rate_time)])
        if s.optimizer in MEASURED:
            nodes = np.linspace(0.0, s.t1, s.basis + 1)
            eye = np.eye(s.basis + 1)
            self._H = np.column_stack([np.interp(self.plant.t, nodes, eye[j]) for j in range(s.basis + 1)])
            # ū = H p[:B] (hat-function coefficients [N m]), then the learned initial rates [rad/s]
            self._p = np.concatenate([np.zeros((s.basis + 1) * n), self.dy0 if s.learn_rates else []])
            self._mu, self._slow = 1e-2, 0
            self._win = self.cost.nu2 > 0
            self._sq_clear = np.sqrt(s.weights.lam_h * self.cost.nu2[self._win] * self.cost.quad[self._win])
            # with learned rates: toe above the ground, touchdown descent and lift-off, normal force
            self._sq_ground = np.append(np.sqrt(s.weights.lam_h * self.cost.quad), [math.sqrt(s.lam_x) * s.rate_time] * 2)
            self._sq_normal = np.sqrt(s.lam_normal * 2.0 * self.cost.quad[::2])
            if s.limits:
                self._limits = _Limits(biped, self.plant, s.mu)
            self._sq_u = np.sqrt(self.cost.quad[:, None] * self.cost.lam_u)
            self._D = math.sqrt(s.lam_x) * np.concatenate([np.ones(n), np.full(n, s.rate_time)])
            self._J: np.ndarray | None = None  # broyden: the residual's Jacobian estimate
            self._fails, self._fresh = 0, False

    # ------------------------------------------------------------------ pieces
    def _set_x0(self, x0: np.ndarray) -> None:
        n = self.biped.nq
        self.x0 = np.asarray(x0, dtype=float).copy()
        self.dy0 = self.x0[n:]
        self.dy_minus_true = self.plant.true_pre_impact_velocity(self.y_minus, self.dy0)  # reporting only

    def _trial(self, x0, ubar) -> Experiment:
        self.trials += 1
        return self.plant.run(x0, ubar)

    def _learn_impact(self, e: Experiment) -> None:
        if e.status == "nan":
            return
        X = np.ones(self.x_ref.size + 1)
        n = e.y_post.size
        X[:n] = e.y_post - self.x_ref[:n]
        X[n:-1] = e.dy_post - self.x_ref[n:]
        self.rls.update(X, e.dy[-1])

    @property
    def dy_minus_estimate(self) -> np.ndarray:
        """ỹ_d⁻: with ``reference='eq31'`` Eq. 31, Φ at the initial state (the last column of Φ unless
        rates are learned); with 'anchored' the RLS model's first-order expansion about the last
        accepted trial's measured pair instead of about x_ref, ẏ(t1) + Φ_x (x(t0) - x⁺) (Φ_x: Φ
        without its last column): its fixed point is x⁺ = x(t0) whatever Φ_x's error, which sets
        only the rate of convergence."""
        e = self.current
        if self.s.reference == "anchored" and e is not None and e.status != "nan":
            return e.dy[-1] + self.rls.Phi[:, :-1] @ (self.x0 - np.concatenate([e.y_post, e.dy_post]))
        return self.rls.Phi @ np.concatenate([self.x0 - self.x_ref, [1.0]])

    def reference(self) -> np.ndarray:
        """The estimated reference ỹ_d(t) (Eq. 32); the same array until the impact model, the
        initial state or the current trial changes."""
        Phi, count, x0, e, ref = self._ref
        if not (Phi is self.rls.Phi and count == self.rls.count and x0 is self.x0 and e is self.current):
            ref = self.cost.reference(self.dy_minus_estimate, self.y_minus)
            self._ref = (self.rls.Phi, self.rls.count, self.x0, self.current, ref)
        return ref

    def _residual(self, e: Experiment, x0: np.ndarray | None = None) -> np.ndarray:
        """The 'lm' cost as ½|r|²: measured periodicity (about ``x0``, default the current initial
        state), clearance (Eq. 18), toe above the ground (with learned rates), input (Eq. 21)."""
        r_t = self._D * (np.concatenate([e.y_post, e.dy_post]) - (self.x0 if x0 is None else x0))
        r_c = self._sq_clear * penalty(e.toe[self._win], self.s.weights.h_d)
        r_u = (self._sq_u * e.ubar).ravel()
        if not self.s.learn_rates:
            return np.concatenate([r_t, r_c, r_u])
        s = self.s
        descent = max(0.0, float(self.plant.toe_rate(e.y[-1:], e.dy[-1:])[0]) + s.touchdown_rate)
        lift = max(0.0, s.liftoff_rate - float(e.liftoff))
        R = self.plant.ground_force(e, 2)  # every other sample: the normal force's rows, and the limits'
        Rz = R[:, 1] / (self.biped.mass * self.biped.gravity)
        r_g = self._sq_ground * np.concatenate([np.minimum(e.toe, 0.0), [descent, lift]])
        r_n = self._sq_normal * np.minimum(0.0, Rz - s.normal_force)
        if not s.limits:
            return np.concatenate([r_t, r_c, r_g, r_n, r_u])
        r_l = (self._sq_normal[:, None] * self._limits.shortfall(e, R)).ravel()
        return np.concatenate([r_t, r_c, r_g, r_n, r_l, r_u])

    def _terms(self, e: Experiment, ref: np.ndarray | None = None) -> dict:
        """The cost's terms of ``e`` under ``ref`` (default: the current reference); the last ones
        are kept (an iteration scores its current trial under the reference its record used)."""
        ref = self.reference() if ref is None else ref
        if self._scored[0] is e and self._scored[1] is ref:
            return dict(self._scored[2])
        terms = self._score(e, ref)
        self._scored = (e, ref, terms)
        return dict(terms)

    def _score(self, e: Experiment, ref: np.ndarray) -> dict:
        if self.s.optimizer == "terminal":
            terms = self.cost.terms(e.ubar, e.y, ref, e.toe)
            r_t = self._terminal_residual(e, ref)
            terms["terminal"] = 0.5 * float(r_t @ r_t)
            terms["total"] += terms["terminal"]
            return terms
        if self.s.optimizer not in MEASURED:
            return self.cost.terms(e.ubar, e.y, ref, e.toe)
        r = self._residual(e)
        i = 2 * self.biped.nq
        j = i + int(self._win.sum())
        k = r.size - self._sq_u.size  # the contact rows (and the limits') end where the input's begin
        per, clr, con, inp = (0.5 * float(np.sum(part**2)) for part in (r[:i], r[i:j], r[j:k], r[k:]))
        return {"periodic": per, "clearance": clr, "contact": con, "input": inp, "total": per + clr + con + inp}

    def _cost(self, e: Experiment, ref: np.ndarray | None = None) -> float:
        if e.status == "nan":
            return math.inf
        return self._terms(e, ref)["total"]

    def _record(self) -> None:
        e = self.current
        terms = self._terms(e)
        self.cost_history.append(terms["total"])
        self.term_history.append(terms)
        self.est_history.append(float(np.linalg.norm(self.dy_minus_estimate - self.dy_minus_true)))
        self.K_history.append(self.step)
        self.trials_history.append(self.trials)
        if terms["total"] < self.best_cost:
            self.best_cost, self.best_ubar = terms["total"], e.ubar

    def start(self) -> None:
        """Step 1: the first experiment with ū = 0; the first RLS update."""
        e = self._trial(self.x0, self.ubar)
        self.first = e
        if e.status == "nan":
            self.status, self.reason = LearnStatus.NAN, "the first trial blew up; lower the step (more samples) or the gains"
            self.current = e
            return
        self._learn_impact(e)
        self.current = e
        self._record()

    def adjoint(self, e: Experiment, u_a: np.ndarray, eps: float, law: str | None = None) -> np.ndarray:
        """(δΣ̄(ū))*(u_a) from experiments alone (Eqs. 2, 5, 26): 1 (2-step law) or 2 (3-step)
        trials beside ``e``; ``law`` defaults to the settings'."""
        s = self.s
        if (law or s.law) == "2step":
            probe = self._trial(self.x0, e.ubar + eps * reverse(u_a))
            self._learn_impact(probe)
            return reverse(probe.y - e.y) / eps
        psi0 = np.concatenate([e.y[-1], -e.dy[-1]])
        if s.reverse_input == "derived":
            w = reverse(e.ubar) - 2.0 * self.plant.kd * reverse(e.dy)
        else:
            w = self.plant.kp * reverse(e.y) - self.plant.kd * reverse(e.dy)
        base = self._trial(psi0, w)
        probe = self._trial(psi0, w + eps * reverse(u_a))
        return reverse(probe.y - base.y) / eps

    def _ip(self, a: np.ndarray, b: np.ndarray) -> float:
        return float(np.sum(self.cost.quad[:, None] * a * b))

    def _smooth(self, g: np.ndarray) -> np.ndarray:
        """The preconditioner (I - ℓ² d²/dt²)⁻¹ (zero slope at t0, t1), ℓ = ``smooth`` [s]: a positive
        definite K_(i) of Eq. 7 that keeps updates from growing kinks faster than ℓ (position-only
        penalties cannot see a last-moment velocity kink). Identity for ℓ = 0."""
        ell = self.s.smooth
        if ell <= 0:
            return g
        S = g.shape[0]
        c = (ell / (self.s.t1 / (S - 1))) ** 2
        ab = np.zeros((3, S))
        ab[0, 1:] = -c
        ab[1, :] = 1.0 + 2.0 * c
        ab[1, 0] = ab[1, -1] = 1.0 + c
        ab[2, :-1] = -c
        return scipy.linalg.solve_banded((1, 1), ab, g)

    def _direction(self, u: np.ndarray, grad: np.ndarray) -> tuple[np.ndarray, float]:
        """Search direction and first step: -grad with step K (Eq. 7), or with ``optimizer='lbfgs'``
        -H grad, H the limited-memory BFGS inverse Hessian in the L2 inner product (a positive
        definite K_(i) of Eq. 7 learned from the gradients of past iterations), step 1."""
        if self._pairs is None:
            return -self._smooth(grad), self.K
        S, Y = self._pairs
        if self._prev is not None:
            s_k, y_k = u - self._prev[0], grad - self._prev[1]
            if self._ip(s_k, y_k) > 1e-12 * math.sqrt(self._ip(s_k, s_k) * self._ip(y_k, y_k)):
                S.append(s_k)
                Y.append(y_k)
                if len(S) > self.s.memory:
                    S.pop(0)
                    Y.pop(0)
        self._prev = (u, grad)
        if not S:
            return -self._smooth(grad), self.K
        q = grad.copy()
        alphas = []
        for s_i, y_i in zip(reversed(S), reversed(Y)):
            a = self._ip(s_i, q) / self._ip(y_i, s_i)
            alphas.append(a)
            q -= a * y_i
        Pq = self._smooth(q)
        PY = self._smooth(Y[-1])
        r = Pq * (self._ip(S[-1], Y[-1]) / self._ip(Y[-1], PY))
        for (s_i, y_i), a in zip(zip(S, Y), reversed(alphas)):
            b = self._ip(y_i, r) / self._ip(y_i, s_i)
            r += (a - b) * s_i
        return -r, 1.0

    def _excite(self, u: np.ndarray) -> None:
        """Persistent excitation of the impact-map estimate about the new iterate."""
        a, b = self._rng.uniform(-self.s.excite, self.s.excite, (2, self.biped.nq))
        self._learn_impact(self._trial(self.x0, u + a + b * (self.plant.t / self.s.t1)[:, None]))

    def _iterate_lm(self) -> None:
        """One Levenberg-Marquardt update of the hat-function coefficients, Jacobian by experiments."""
        s, e = self.s, self.current
        r = self._residual(e)
        J = self._probes()
        if J is None:
            return
        A, g = J.T @ J, J.T @ r
        old = 0.5 * float(r @ r)
        while True:
            _, p, x0, trial = self._damped_trial(A, g)
            new = 0.5 * float(np.sum(self._residual(trial, x0) ** 2)) if trial.status != "nan" else math.inf
            if self._lowers(trial, old, new):
                self._mu = max(self._mu / 3.0, 1e-12)
                break
            self._mu *= 4.0
            if self._mu > 1e10:
                self.status, self.reason = (
                    LearnStatus.CONVERGED,
                    f"iteration {self.iteration + 1}: no damped step lowers the cost {old:.6g}",
                )
                return
        if self._take(p, x0, trial, old, new, learn=True):
            self.status, self.reason = (
                LearnStatus.CONVERGED,
                f"iteration {self.iteration}: 3 steps in a row lowered the cost by less than {s.tol:g}",
            )
        self._check_goal()

    def _damped_trial(self, A: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, Experiment]:
        """The Levenberg-Marquardt step dp of the normal equations (A, g) at the present damping, the
        new coefficients p, the trial's initial state and the trial run with them."""
        s, n = self.s, self.biped.nq
        nu = (s.basis + 1) * n
        dp = -np.linalg.solve(A + self._mu * np.diag(np.diag(A) + 1e-12), g)
        p = self._p + dp
        x0 = np.concatenate([self.y0, p[nu:]]) if s.learn_rates else self.x0
        return dp, p, x0, self._trial(x0, self._H @ p[:nu].reshape(s.basis + 1, n))

    def _lowers(self, trial: Experiment, old: float, new: float) -> bool:
        """A damped step is accepted when its trial ran, did not newly fall, and lowered the cost."""
        return trial.status != "nan" and not (trial.status == "fell" and self.current.status != "fell") and new < old

    def _take(self, p: np.ndarray, x0: np.ndarray, trial: Experiment, old: float, new: float, learn: bool) -> bool:
        """Accept ``trial`` (coefficients p, initial state x0) as the new iterate; ``learn``: also feed
        it to the impact-map estimate (Broyden has already learnt from every trial). True after 3
        accepted steps in a row that lowered the cost by less than ``tol``."""
        self._p = p
        self._set_x0(x0)
        if self.s.excite > 0:
            self._excite(trial.ubar)
        if learn:
            self._learn_impact(trial)
        self.iteration += 1
        self.current = trial
        self.step = self._mu
        self._record()
        self._slow = self._slow + 1 if old - new < self.s.tol * old else 0
        return self._slow >= 3

    def _probe_jacobian(self) -> None:
        """The residual's Jacobian in p by forward differences: one batch of ``fd_step`` probes about
        the current iterate (B + 1 trials with the base, all counted)."""
        J = self._probes()
        if J is None:
            return
        self._J = J
        self._fresh, self._fails = True, 0

    def _probes(self) -> np.ndarray | None:
        """One batch of ``fd_step`` forward-difference probes about the current iterate (B + 1
        trials with the base, all counted): the residual's Jacobian in p, or None (status 'nan')."""
        s, e, n = self.s, self.current, self.biped.nq
        B, nu = self._p.size, (s.basis + 1) * n
        dU = np.zeros((B + 1, s.samples + 1, n))
        X0 = np.repeat(self.x0[None], B + 1, 0)
        for j in range(nu):
            dU[j + 1, :, j % n] = s.fd_step * self._H[:, j // n]
        for j in range(nu, B):
            X0[j + 1, n + j - nu] += s.fd_step
        trials = self.plant.run_batch(X0, e.ubar + dU)
        self.trials += B + 1
        self.probe_trials += B + 1
        if any(t.status == "nan" for t in trials):
            self.status, self.reason = LearnStatus.NAN, f"iteration {self.iteration + 1}: a perturbed trial blew up"
            return None
        r0 = self._residual(trials[0])
        return np.column_stack([(self._residual(t, x) - r0) / s.fd_step for t, x in zip(trials[1:], X0[1:])])

    def _y_rows(self) -> slice:
        """Rows of the residual that are functions of the output y alone (clearance, toe above the
        ground): the ones whose gradient the variational-symmetry adjoint gives exactly."""
        i = 2 * self.biped.nq
        j = i + int(self._win.sum()) + (self.s.samples + 1 if self.s.learn_rates else 0)
        return slice(i, j)

    def _adjoint_correction(self) -> None:
        """The adjoint Broyden update (Schlenkrich, Griewank & Walther 2010) of the y-rows' ū-columns:
        with σ those rows of the residual, σᵀ∂r/∂ū is ∂_ū ½|σ|², which the 3-step law's two
        experiments give (Eqs. 33-34: L* of ∂_y of the integrand); J is changed by the least rank-one
        amount that makes σᵀJ equal it."""
        s, e, n = self.s, self.current, self.biped.nq
        rows, nu = self._y_rows(), (s.basis + 1) * n
        sigma = self._residual(e)[rows]
        if not sigma @ sigma > 1e-30:
            return
        w = s.weights
        h = e.toe
        dens = np.zeros_like(h)
        dens[self._win] = w.lam_h * self.cost.nu2[self._win] * penalty(h[self._win], w.h_d) * penalty_slope(h[self._win], w.h_d)
        if s.learn_rates:
            dens += w.lam_h * np.minimum(h, 0.0)
        g_y = dens[:, None] * self.plant.toe_height_gradient(e.y)
        peak = float(np.abs(g_y).max())
        if peak == 0.0:
            return
        eps = (s.probe if s.probe is not None else 1.0) / peak
        adj = self.adjoint(e, g_y, eps, law="3step")  # ψ measured, not assumed (Remark 2)
        self.adjoint_trials += 2
        if not np.all(np.isfinite(adj)):
            return
        g = (self._H.T @ (self.cost.quad[:, None] * adj)).ravel()
        Jy = self._J[rows, :nu]
        Jy += np.outer(sigma, g - sigma @ Jy) / (sigma @ sigma)

    def _iterate_broyden(self) -> None:
        """One Levenberg-Marquardt update on the measured residual with a recursively estimated
        Jacobian: forward differences once (and again only when the estimate stops giving descent),
        a Broyden secant update from every trial run, and the adjoint correction of the y-rows."""
        s, e = self.s, self.current
        if self._J is None:
            self._probe_jacobian()
            if self.status != LearnStatus.RUNNING:
                return
        if s.adjoint_rows and not self._fresh:
            self._adjoint_correction()
        r = self._residual(e)
        old = 0.5 * float(r @ r)
        J = self._J
        A, g = J.T @ J, J.T @ r
        dp, p, x0, trial = self._damped_trial(A, g)
        if trial.status != "nan":
            r_new = self._residual(trial, x0)
            new = 0.5 * float(r_new @ r_new)
            J += np.outer(r_new - r - J @ dp, dp) / (dp @ dp)  # Broyden's secant update from this trial
            self._learn_impact(trial)
        else:
            new = math.inf
        if self._lowers(trial, old, new):
            self._mu = max(self._mu / 3.0, 1e-12)
            self._fails = 0
            self._fresh = False
        else:
            self._mu *= 4.0
            self._fails += 1
            if self._fails >= s.refresh_after and not self._fresh:
                self._probe_jacobian()
            elif self._mu > 1e10:
                self.status, self.reason = (
                    LearnStatus.CONVERGED,
                    f"iteration {self.iteration + 1}: no damped step lowers the cost {old:.6g}",
                )
            return
        if self._take(p, x0, trial, old, new, learn=False):
            if not self._fresh:
                self._probe_jacobian()
                self._slow = 0
            else:
                self.status, self.reason = (
                    LearnStatus.CONVERGED,
                    f"iteration {self.iteration}: 3 steps in a row lowered the cost by less than {s.tol:g}",
                )
        self._check_goal()

    # ------------------------------------------------------------------ optimizer 'terminal'
    def _terminal_residual(self, e: Experiment, ref: np.ndarray) -> np.ndarray:
        """√λ_x (y(t1) - y_d⁻, rate_time (ẏ(t1) - ỹ_d⁻)): the state at t1, before the touchdown,
        against Eq. 32's reference there (``ref``'s last sample and slope: the estimated ỹ_d⁻)."""
        n = self.biped.nq
        dy_d = (ref[-1] - ref[0]) / self.s.t1
        return self._D[: 2 * n] * np.concatenate([e.y[-1] - ref[-1], e.dy[-1] - dy_d])

    def _paper_residual(self, e: Experiment, ref: np.ndarray) -> np.ndarray:
        """Γ̂ (Eq. 21 under the reference ``ref``) plus the terminal term as ½|r|²: the window
        tracking, clearance and input integrands as square roots (trapezoid weights), then the
        terminal residual."""
        w, c = self.s.weights, self.cost
        r_y = np.sqrt((c.quad * c.nu1)[:, None] * c.lam_y) * (e.y - ref)
        r_c = np.sqrt(c.quad * w.lam_h * c.nu2) * penalty(e.toe, w.h_d)
        r_u = np.sqrt(c.quad[:, None] * c.lam_u) * e.ubar
        return np.concatenate([r_y[c.nu1 > 0].ravel(), r_c[c.nu2 > 0], r_u.ravel(), self._terminal_residual(e, ref)])

    def terminal_directions(self, e: Experiment) -> np.ndarray:
        """The terminal-state adjoint (variational symmetry, Eqs. 2, 5): ψ is run from (y(t1), -ẏ(t1))
        with w̄ (the 3-step law's first experiment, measured, not assumed as in Remark 2) and again
        from that state with each coordinate perturbed; R of each output difference is the adjoint
        of the map ū -> x(t1) applied to one covector (the covector is a fixed invertible pairing
        of the perturbation through M(y(t1)), so the 2n outputs span the row space of that map, which
        holds the minimum-norm Gauss-Newton step; perturbing ψ's rates by β pairs exactly with
        (M β)·δy(t1), M the view mass matrix at y(t1)). 2n + 1 trials; per unit perturbation
        ([N m s/rad] and [N m s²/rad]), (2n, N+1, n), or (0, N+1, n) if a run blew up."""
        s, n = self.s, self.biped.nq
        psi0 = np.concatenate([e.y[-1], -e.dy[-1]])
        if s.reverse_input == "derived":
            w = reverse(e.ubar) - 2.0 * self.plant.kd * reverse(e.dy)
        else:
            w = self.plant.kp * reverse(e.y) - self.plant.kd * reverse(e.dy)
        delta = np.concatenate([np.full(n, 1e-4), np.full(n, 1e-3)])  # [rad], [rad/s]
        X0 = np.vstack([psi0, psi0 + np.diag(delta)])
        runs = self.plant.run_batch(X0, np.repeat(w[None], 2 * n + 1, 0))
        self.trials += 2 * n + 1
        self.adjoint_trials += 2 * n + 1
        dirs = np.array([reverse(r.y - runs[0].y) / d for r, d in zip(runs[1:], delta)])
        if not (np.all(np.isfinite(dirs)) and np.abs(dirs).max(axis=(1, 2)).min() > 0):
            return np.zeros((0,) + e.ubar.shape)
        return dirs

    def _iterate_terminal(self) -> None:
        """One update of the paper's learner with the terminal state's information: the cost is
        Γ̂ (Eq. 21, Eq. 32's estimated reference) plus ½ λ_x |x(t1) - (y_d⁻, ỹ_d⁻)|² (angles, and
        rates times ``rate_time``); its gradient comes from the law (2 or 1 experiments, Eqs. 33-38)
        and the terminal state's adjoint directions from ``terminal_directions``; the step is a
        damped Gauss-Newton (Levenberg-Marquardt) one in the span of these 2n + 1 directions, with
        that span's Jacobian of the whole residual from 2n + 1 forward-difference trials (``fd_step``
        [N m] along each). A rejected step raises the damping and is tried again (a trial each)."""
        s, e = self.s, self.current
        ref = self.reference()  # one reference for this iteration's gradient, model and acceptance
        g_y = self.cost.grad_y(e.y, ref, e.toe)
        peak = float(np.abs(g_y).max())
        eps = s.eps if s.probe is None or peak * s.eps <= s.probe else s.probe / peak
        grad = self.cost.grad_u(e.ubar) + self.adjoint(e, g_y, eps)
        self.adjoint_trials += 1 if s.law == "2step" else 2
        dirs = self.terminal_directions(e)
        dirs = dirs / np.abs(dirs).max(axis=(1, 2))[:, None, None]  # each at peak 1 N m
        if np.all(np.isfinite(grad)) and np.abs(grad).max() > 0:
            dirs = np.concatenate([dirs, (grad / np.abs(grad).max())[None]])
        if len(dirs) == 0:
            self.status, self.reason = LearnStatus.NAN, f"iteration {self.iteration + 1}: the adjoint experiments blew up"
            return
        probes = self.plant.run_batch(self.x0, np.concatenate([e.ubar[None], e.ubar + s.fd_step * dirs]))
        self.trials += len(probes)
        self.probe_trials += len(probes)
        if any(t.status == "nan" for t in probes):
            self.status, self.reason = LearnStatus.NAN, f"iteration {self.iteration + 1}: a perturbed trial blew up"
            return
        for t in probes:
            self._learn_impact(t)
        r = self._paper_residual(probes[0], ref)
        A = np.column_stack([(self._paper_residual(t, ref) - r) / s.fd_step for t in probes[1:]])
        H, g = A.T @ A, A.T @ r
        old = 0.5 * float(r @ r)
        while True:
            c = -np.linalg.solve(H + self._mu * np.diag(np.diag(H) + 1e-12), g)
            trial = self._trial(self.x0, e.ubar + np.tensordot(c, dirs, 1))
            new = self._cost(trial, ref)
            if trial.status != "nan" and not (trial.status == "fell" and e.status != "fell") and new < old:
                self._mu = max(self._mu / 3.0, 1e-12)
                break
            self._mu *= 4.0
            if self._mu > 1e10:
                self.status, self.reason = LearnStatus.STALLED, f"iteration {self.iteration + 1}: no damped step lowers the cost {old:.6g}"
                return
        self._learn_impact(trial)
        self.iteration += 1
        self.current = trial
        self.step = self._mu
        self._record()
        if s.goal > 0 and gait_metrics(self, trial, contact_forces=False)["terminal_periodicity_error"] <= s.goal:
            self.status, self.reason = (
                LearnStatus.CONVERGED,
                f"iteration {self.iteration}: periodic to {s.goal:g} (|x(t1)+ - x(t0)|)",
            )
        self._check_goal()

    def walking(self, e: Experiment) -> bool:
        """The walking checks of a trial: periodic to ``goal`` after the touchdown, a real touchdown
        (toe descending, the old stance lifting off), and where the robot can clear the ground
        (λ_h > 0) the toe at 0.8 h_d or higher at mid-step and above the ground through the step."""
        if e.status != "ok":
            return False
        m = gait_metrics(self, e, contact_forces=False)
        ok = m["terminal_periodicity_error"] <= self.s.goal and m["toe_rate_t1"] < 0 and m["liftoff_rate"] > 0
        if self.s.weights.lam_h > 0:
            ok = ok and m["min_toe_clearance_mid"] >= 0.8 * m["h_d"] and m["min_toe_height_inner"] > 0
        return bool(ok)

    def _check_goal(self) -> None:
        if self.trials_to_gait is None and self.walking(self.current):
            self.trials_to_gait = self.trials
            if self.s.goal > 0 and self.status == LearnStatus.RUNNING:
                self.status, self.reason = (
                    LearnStatus.CONVERGED,
                    f"iteration {self.iteration}: a periodic walking gait (periodicity <= {self.s.goal:g})",
                )

    def iterate(self) -> None:
        """One learning update (Eqs. 33-35 or 37-38) with step control, or one LM update."""
        s = self.s
        if s.optimizer == "lm":
            self._iterate_lm()
            return
        if s.optimizer == "broyden":
            self._iterate_broyden()
            return
        if s.optimizer == "terminal":
            self._iterate_terminal()
            return
        e = self.current
        ref = self.reference()
        g_y = self.cost.grad_y(e.y, ref, e.toe)
        eps = s.eps
        peak = float(np.abs(g_y).max())
        if s.probe is not None and peak * eps > s.probe:
            eps = s.probe / peak
        for _ in range(4):  # a probe that blows up is retried ten times smaller
            grad = self.cost.grad_u(e.ubar) + self.adjoint(e, g_y, eps)
            if np.all(np.isfinite(grad)):
                break
            eps *= 0.1
        if not np.all(np.isfinite(grad)):
            self.status, self.reason = LearnStatus.NAN, f"iteration {self.iteration + 1}: the probing trial blew up"
            return
        d, step = self._direction(e.ubar, grad)
        old = self._cost(e, ref)
        while True:
            cand = e.ubar + step * d
            trial = self._trial(self.x0, cand)
            new = self._cost(trial, ref)  # both under the reference the gradient used
            if not s.step_control:
                break
            fell = trial.status == "fell" and e.status != "fell"
            if trial.status != "nan" and not fell and new < old:
                break
            step *= 0.5
            if step < s.K_min:
                self.status, self.reason = (
                    LearnStatus.STALLED,
                    f"iteration {self.iteration + 1}: no step down to {s.K_min:g} lowers the cost",
                )
                return
        if s.excite > 0:
            self._excite(cand)
        self._learn_impact(trial)  # Eq. 30 with the new forward trial's data
        if self._pairs is None or not self._pairs[0]:
            self.K = step
        self.iteration += 1
        if trial.status == "nan" or (trial.status == "fell" and e.status != "fell"):
            self.status = LearnStatus(str(trial.status))
            what = "fell" if trial.status == "fell" else "blew up"
            self.reason = f"iteration {self.iteration}: the robot {what} in the trial; keeping the best iterate"
            return
        self.current = trial
        self._record()
        self.step = step
        if s.step_control and (self._pairs is None or not self._pairs[0]):
            self.K = min(self.K * s.grow, s.K_max)
        elif not s.step_control:
            self.rises = self.rises + 1 if new > old else 0
            if self.rises >= s.patience:
                self.status, self.reason = LearnStatus.DIVERGED, f"the cost rose {s.patience} iterations in a row (last {new:.4g})"

    # ------------------------------------------------------------------ runs
    @check.checked(checkpoint=check.optional(check.path), progress=check.flag)
    def run(self, iterations: int, checkpoint: str | Path | None = None, every: int = 100, progress: bool = False) -> LearnResult:
        """Learn until ``iterations`` updates are done (counting those of a resumed run). With
        ``checkpoint``, the learner is saved there every ``every`` iterations and at the end; on
        Ctrl-C (status 'interrupted') the state at the end of the last whole iteration is saved, so
        that a resume continues exactly as if never interrupted. A Ctrl-C before the first trial
        has ended raises its KeyboardInterrupt: there is nothing learned to return or keep."""
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise PinbipedError(f"every must be a positive number of iterations, got {every!r}")
        if isinstance(iterations, bool) or not isinstance(iterations, int) or not 1 <= iterations <= MAX_ITERATIONS:
            raise PinbipedError(f"iterations must be a whole number from 1 to {MAX_ITERATIONS:,}, got {iterations!r}")
        t_start = time.perf_counter()
        bar = None
        state = None  # the state after the last whole iteration (what Ctrl-C saves)
        try:
            if self.current is None:
                self.start()
            if checkpoint is not None:
                state = self._state()
            if progress:
                from tqdm import tqdm

                bar = tqdm(
                    total=iterations,
                    initial=self.iteration,
                    unit="it",
                    desc=f"ILC {self.s.optimizer if self.s.optimizer in (*MEASURED, 'terminal') else self.s.law}",
                )
            while self.status == LearnStatus.RUNNING and self.iteration < iterations:
                self.iterate()
                if checkpoint is not None:
                    state = self._state()
                if bar is not None:
                    bar.update(self.iteration - bar.n)
                    bar.set_postfix(cost=f"{self.cost_history[-1]:.4g}", step=f"{self.step:.3g}", trials=self.trials)
                if checkpoint is not None and self.iteration % every == 0:
                    self.save(checkpoint, state)
        except KeyboardInterrupt:
            if self.current is None:  # before the first trial ended: nothing learned, nothing to keep
                raise
            self.status, self.reason = LearnStatus.INTERRUPTED, f"interrupted after {self.iteration} iterations"
            if bar is not None:  # cleared, not left as a line above the interrupt's message
                bar.leave = False
        finally:
            if bar is not None:
                bar.close()
        if self.status == LearnStatus.RUNNING:
            self.status = LearnStatus.DONE
        if checkpoint is not None and self.status == LearnStatus.INTERRUPTED:
            if state is not None:
                self.save(checkpoint, state)
        elif checkpoint is not None:
            self.save(checkpoint)
        return self.result(time.perf_counter() - t_start)

    def result(self, seconds: float = 0.0) -> LearnResult:
        """The run so far, with the metrics of the best iterate's experiment."""
        best = self.current  # the last accepted trial; re-run the best input if that is another one
        if self.best_ubar is not best.ubar and not np.array_equal(self.best_ubar, best.ubar):
            best = self.plant.run(self.x0, self.best_ubar)
        return LearnResult(
            self.status,
            self.reason,
            self.iteration,
            self.trials,
            seconds,
            list(self.cost_history),
            list(self.term_history),
            list(self.est_history),
            list(self.K_history),
            self.first,
            best,
            self.dy_minus_estimate,
            self.dy_minus_true,
            self.rls.Phi[:, :-1].copy(),
            self.plant.true_inverse_jacobian(self.y0, self.dy0),
            gait_metrics(self, best),
            list(self.trials_history),
            self.trials_to_gait,
            self.probe_trials,
            self.adjoint_trials,
        )

    # ------------------------------------------------------------------ checkpoints
    def save(self, path: str | Path, state: tuple[dict, int] | None = None) -> None:
        """Everything needed to continue bit-identically, written atomically (.npz): the learner
        now, or ``state`` (taken by ``_state`` after an earlier iteration)."""
        arrays, n_hist = self._state() if state is None else state
        write_checkpoint(
            path,
            {
                **arrays,
                "cost_history": np.array(self.cost_history[:n_hist]),
                "est_history": np.array(self.est_history[:n_hist]),
                "K_history": np.array(self.K_history[:n_hist]),
                "trials_history": np.array(self.trials_history[:n_hist], dtype=int),
                "terms": np.array(json.dumps(self.term_history[:n_hist])),
            },
        )

    def _state(self) -> tuple[dict, int]:
        """The learner's state as checkpoint arrays (copies of what iterations change in place),
        histories by their length (they only grow): cheap enough to take after every iteration."""
        arrays = {
            "settings": np.array(self.s.to_json()),
            "robot": np.array(self.biped.name),
            **_pack("current", self.current),
            **_pack("first", self.first),
            "plant_sub": np.array(self.plant.sub),
            "best_ubar": self.best_ubar,
            "scalars": np.array([self.K, self.iteration, self.trials, self.rises, self.best_cost]),
            "status": np.array(json.dumps([self.status, self.reason])),
            "lbfgs_s": np.array(self._pairs[0] if self._pairs else []).reshape(-1, *self.ubar.shape),
            "lbfgs_y": np.array(self._pairs[1] if self._pairs else []).reshape(-1, *self.ubar.shape),
            "lbfgs_prev": np.array(self._prev if self._prev is not None else []).reshape(-1, *self.ubar.shape),
            "step": np.array(self.step),
            "rng": np.array(json.dumps(self._rng.bit_generator.state)),
            "lm": np.concatenate([[self._mu, self._slow], self._p]) if self.s.optimizer in MEASURED else np.zeros(0),
            "broyden": np.array(
                [
                    self._fails,
                    self._fresh,
                    -1 if self.trials_to_gait is None else self.trials_to_gait,
                    self.probe_trials,
                    self.adjoint_trials,
                ]
            )
            if self.s.optimizer in MEASURED
            else np.zeros(0),
            "terminal": np.array(
                [self._mu, -1 if self.trials_to_gait is None else self.trials_to_gait, self.probe_trials, self.adjoint_trials]
                if self.s.optimizer == "terminal"
                else []
            ),
            "broyden_J": self._J.copy() if self.s.optimizer == "broyden" and self._J is not None else np.zeros((0, 0)),
            **{f"rls_{k}": v for k, v in self.rls.state().items()},
        }
        return arrays, len(self.cost_history)

    @classmethod
    def resume(cls, biped: Biped, settings: ILCSettings, path: str | Path) -> ILCLearner:
        """A learner continuing the checkpoint at ``path`` (same robot and settings, or PinbipedError)."""
        z = read_checkpoint(path, biped.name, settings.to_json())
        self = cls(biped, settings)
        check_arrays(path, z, self._checkpoint_shapes())
        try:
            self._restore(z)
        except (ValueError, TypeError, KeyError, IndexError) as exc:  # text fields that are not this learner's
            raise PinbipedError(f"checkpoint {path}: damaged ({type(exc).__name__}: {exc}); start without --resume") from None
        return self

    def _checkpoint_shapes(self) -> dict:
        """The shapes of the checkpoint arrays this learner needs (None: any length)."""
        S, n = self.s.samples + 1, self.biped.nq
        shapes = {"best_ubar": (S, n), "scalars": (5,), "plant_sub": (), "step": (), "rls_count": ()}
        shapes.update({"rls_W": self.rls.W.shape, "rls_Phi": self.rls.Phi.shape})
        shapes.update({k: (None, S, n) for k in ("lbfgs_s", "lbfgs_y", "lbfgs_prev")})
        for p in ("current", "first"):
            shapes.update({f"{p}_{k}": (S, n) for k in ("y", "dy", "ubar")})
            shapes.update({f"{p}_t": (S,), f"{p}_toe": (S,), f"{p}_fall": (S,), f"{p}_status": (), f"{p}_liftoff": ()})
            shapes.update({f"{p}_y_post": (n,), f"{p}_dy_post": (n,), f"{p}_step": (2,)})
        if self.s.optimizer == "terminal":
            shapes["terminal"] = (4,)
        if self.s.optimizer in MEASURED:
            shapes.update({"lm": (2 + self._p.size,), "broyden": (5,)})
            if self.s.optimizer == "broyden":
                shapes["broyden_J"] = (None, self._p.size)
        return shapes

    def _restore(self, z: dict) -> None:
        settings = self.s
        K, it, trials, rises, best = z["scalars"]
        self.K, self.iteration, self.trials, self.rises, self.best_cost = float(K), int(it), int(trials), int(rises), float(best)
        self.cost_history = [float(c) for c in z["cost_history"]]
        self.est_history = [float(c) for c in z["est_history"]]
        self.K_history = [float(c) for c in z["K_history"]]
        self.trials_history = [int(c) for c in z["trials_history"]]
        self.term_history = json.loads(str(z["terms"]))
        self.rls.restore({k[4:]: z[k] for k in z if k.startswith("rls_")})
        status, reason = json.loads(str(z["status"]))
        if status not in LearnStatus.__members__.values():
            raise ValueError(f"unknown status '{status}' (one of {[m.value for m in LearnStatus]})")
        status = LearnStatus(status)
        resumable = (LearnStatus.DONE, LearnStatus.INTERRUPTED)
        self.status, self.reason = (LearnStatus.RUNNING, "") if status in resumable else (status, reason)
        self.first, self.current = _unpack(z, "first"), _unpack(z, "current")
        self.plant.sub = int(z["plant_sub"])
        self.best_ubar = z["best_ubar"]
        self.step = float(z["step"])
        self._rng.bit_generator.state = json.loads(str(z["rng"]))
        if self._pairs is not None:
            self._pairs = (list(z["lbfgs_s"]), list(z["lbfgs_y"]))
            self._prev = tuple(z["lbfgs_prev"]) if len(z["lbfgs_prev"]) else None
        if settings.optimizer == "terminal":
            mu, to_gait, self.probe_trials, self.adjoint_trials = float(z["terminal"][0]), *(int(v) for v in z["terminal"][1:])
            self._mu, self.trials_to_gait = mu, None if to_gait < 0 else to_gait
        if settings.optimizer in MEASURED:
            self._mu, self._slow, self._p = float(z["lm"][0]), int(z["lm"][1]), z["lm"][2:].copy()
            fails, fresh, to_gait, self.probe_trials, self.adjoint_trials = (int(v) for v in z["broyden"])
            self._fails, self._fresh, self.trials_to_gait = fails, bool(fresh), None if to_gait < 0 else to_gait
            self._J = z["broyden_J"].copy() if z["broyden_J"].size else None
            if settings.learn_rates:
                self._set_x0(np.concatenate([self.y0, self._p[(settings.basis + 1) * self.biped.nq :]]))


def _pack(prefix: str, e: Experiment) -> dict:
    """An experiment's fields as checkpoint arrays (re-running it could integrate it differently:
    the plant's RK4 substeps follow the trials before it)."""
    return {f"{prefix}_{k}": np.asarray(getattr(e, k)) for k in Experiment.__dataclass_fields__}


def _unpack(z, prefix: str) -> Experiment:
    fields = {k: z[f"{prefix}_{k}"] for k in Experiment.__dataclass_fields__}
    fields["status"] = str(fields["status"])
    fields["liftoff"] = float(fields["liftoff"])
    return Experiment(**fields)


class _Limits:
    """What the robot can do, as shortfalls per sample (every other one, as the normal force's):
    min(0, slack) / scale for the friction cone (μ R_z - |R_x|, over m g), the ZMP on the sole
    (toe R_z + τ_a and -τ_a - heel R_z, over m g l: ZMP = -τ_a / R_z in [heel, toe]) and each
    limited joint's torque (E_j - |τ_j|, over E_j); each bound tightened by ``MARGIN``, since a
    penalty lets the learned walk lean on it."""

    MARGIN = 0.05

    def __init__(self, biped: Biped, plant, mu: float):
        from .gait_opt import leg_length

        keep = 1.0 - self.MARGIN
        self.plant, self.mu = plant, float(mu) * keep
        cm = plant._cm
        self.mg = biped.mass * biped.gravity
        c = next(i for i, x in enumerate(biped.contacts) if x is cm)
        self.leg = leg_length(biped, c)
        sole = (biped.spec.soles or {}).get(biped.spec.contacts[c])
        heel, toe = sole if sole else (-0.25 * self.leg, 0.25 * self.leg)
        self.heel, self.toe = keep * heel, keep * toe
        m = cm.model
        self.ankle = bool(cm.actuated[0] > 0)
        limited = [(m.idx_vs[j], biped.efforts[m.names[j]]) for j in range(2, m.njoints) if m.names[j] in biped.efforts]
        self.cols = np.array([c for c, _ in limited], dtype=int)
        self.effort = keep * np.array([e for _, e in limited], dtype=float)

    def shortfall(self, e, R: np.ndarray) -> np.ndarray:
        """(samples, rows) of min(0, slack) / scale; R: the trial's ground force at every other
        sample (``PDPlant.ground_force(e, 2)``), computed once for the normal force's rows too."""
        tau = self.plant.pinned(e, 2)[2]
        rows = [(self.mu * R[:, 1] - np.abs(R[:, 0])) / self.mg]
        if self.ankle:
            ta = tau[:, 0]
            rows += [(self.toe * R[:, 1] + ta) / (self.mg * self.leg), (-ta - self.heel * R[:, 1]) / (self.mg * self.leg)]
        if self.cols.size:
            rows += list(((self.effort - np.abs(tau[:, self.cols])) / self.effort).T)
        return np.minimum(0.0, np.column_stack(rows))


@check.checked(biped=check.biped, contact=check.contact_of)
def gravity_stiffness(biped: Biped, contact: int = 0) -> np.ndarray:
    """Diagonal of ∂²U/∂θ² at the upright posture [N m/rad] (negative: gravity tips that angle over)."""
    cm = biped.contacts[contact]
    q, _ = biped.from_view(contact, np.zeros(2 * biped.nq))
    return np.diag(cm.view_gravity_stiffness(q)).copy()


def effective_inertia(biped: Biped, y, contact: int = 0) -> np.ndarray:
    """1/(M⁻¹)_ii in the view angles at the angles ``y`` [kg m²]: each angle's inertia with the
    others free."""
    n = biped.nq
    q, _ = biped.from_view(contact, np.concatenate([np.asarray(y, dtype=float), np.zeros(n)]))
    return 1.0 / np.diag(np.linalg.inv(biped.contacts[contact].view_mass_matrix(q)))


def stable_samples(biped: Biped, kp, kd, t1: float, y, contact: int = 0) -> int:
    """RK4 steps on [0, t1] keeping |λ| h <= 0.75 for the fastest mode of the PD loop at the angles
    ``y`` (RK4's real-axis limit is 2.79; the margin covers the change of M along a step)."""
    n = biped.nq
    q, _ = biped.from_view(contact, np.concatenate([np.asarray(y, dtype=float), np.zeros(n)]))
    M = biped.contacts[contact].view_mass_matrix(q)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, np.diag(kp)), -np.linalg.solve(M, np.diag(kd))]])
    lam = float(np.abs(np.linalg.eigvals(A)).max())
    return max(160, int(math.ceil(t1 * lam / 7.5)) * 10)


@check.checked(
    learner=check.instance(ILCLearner, "an ILCLearner"),
    e=check.instance(Experiment, "an Experiment (a learner's trial: learner.current)"),
    contact_forces=check.flag,
)
def gait_metrics(learner: ILCLearner, e: Experiment, contact_forces: bool = True) -> dict:
    """Walking checks of a trial: periodicity after the touchdown, toe clearance, step, fall; with
    ``contact_forces`` the ground reaction and ZMP too."""
    s = learner.s
    n = learner.biped.nq
    mid = 0.5 * s.t1
    if e.status == "nan":
        return {"terminal_periodicity_error": None, "min_toe_clearance_mid": None, "fell": True}
    window = np.abs(e.t - mid) <= 0.5 * s.weights.dt_mid
    inner = (e.t > 0.1 * s.t1) & (e.t < 0.9 * s.t1)
    x_post = np.concatenate([e.y_post, e.dy_post])
    out = {
        "terminal_periodicity_error": float(np.linalg.norm(x_post - learner.x0)),
        "terminal_angle_error": float(np.abs(e.y_post - learner.y0).max()),
        "terminal_rate_error": float(np.abs(e.dy_post - learner.dy0).max()),
        "min_toe_clearance_mid": float(e.toe[window].min()),
        "toe_height_mid": float(np.interp(mid, e.t, e.toe)),
        "min_toe_height_inner": float(e.toe[inner].min()),
        "toe_height_t1": float(e.toe[-1]),
        "toe_rate_t1": float(learner.plant.toe_rate(e.y[-1:], e.dy[-1:])[0]),
        "liftoff_rate": float(e.liftoff),
        "max_toe_penetration": float(max(0.0, -e.toe[1:].min())),
        "x0": learner.x0.tolist(),
        "step_length": float(e.step[0]),
        "fell": e.status == "fell",
        "trial_status": e.status,
        "h_d": s.weights.h_d,
        "max_input": float(np.abs(e.ubar).max()),
        "n": n,
    }
    if contact_forces:
        out.update(contact_metrics(learner.biped, learner.plant.contact, *learner.plant.pinned(e)).summary())
    return out
