"""The compiled core (``pinbiped._core``) against the Python engine, the reference: the same walks,
the same events and post-impact states to 1e-12, the same statuses and reasons."""

import os
from dataclasses import replace

import numpy as np
import pytest

from pinbiped import Biped, Controller, PinbipedError, SimOptions, core, simulate, simulate_batch

COMPASS_X0 = np.array([-0.27127461798, 0.27127461798, 1.09286681058, 0.37613459353]) + [0.01, -0.01, 0.02, 0.0]

needs_core = pytest.mark.skipif(not core.available(), reason="pinbiped._core is not built here (a setuptools editable install)")


def both(biped, x0=None, controller=None, **kw):
    opt = kw.pop("options", SimOptions())
    c = simulate(biped, controller, x0, options=opt.but(engine="compiled"), **kw)
    p = simulate(biped, controller, x0, options=opt.but(engine="python"), **kw)
    return c, p


def assert_same_walk(c, p, tol=1e-12):
    assert (c.status, c.reason, c.n_steps) == (p.status, p.reason, p.n_steps)
    for a, b in zip(c.events, p.events):
        assert (a.step, a.contact_pre, a.contact_post) == (b.step, b.contact_pre, b.contact_post)
        for name in ("x_post", "q_post", "v_post", "x_pre", "impulse"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=tol, err_msg=name)
        assert abs(a.t - b.t) <= tol and abs(a.stance_x - b.stance_x) <= tol
        assert abs(a.energy_lost - b.energy_lost) <= tol


def test_ci_builds_the_compiled_core():
    """Under CI the extension must be there, so that CI really runs the compiled path."""
    if os.environ.get("CI", "").lower() not in ("1", "true", "yes"):
        pytest.skip("not CI")
    assert core.available(), "pinbiped._core is not importable after pip install ."


@needs_core
@pytest.mark.parametrize("method", ["adaptive", "rk4"])
def test_passive_compass_100_steps_agrees_with_the_python_engine(compass, method):
    c, p = both(compass, COMPASS_X0, steps=100, options=SimOptions(method=method, record=False))
    assert c.n_steps == 100
    assert_same_walk(c, p)


@needs_core
def test_recorded_walk_has_the_python_engines_samples(compass):
    c, p = both(compass, COMPASS_X0, steps=5)
    assert c.t.size == p.t.size and c.t[0] == p.t[0] == 0.0
    np.testing.assert_array_equal(c.contact, p.contact)
    np.testing.assert_array_equal(c.step, p.step)
    # the accepted steps' sizes follow the same control; both records interpolate one solution
    np.testing.assert_allclose(c.t, p.t, atol=1e-6)
    np.testing.assert_allclose(c.q[-1], p.q[-1], atol=1e-12)
    assert c.meta == p.meta


@needs_core
@pytest.mark.parametrize("method", ["adaptive", "rk4"])
def test_rimless_wheel_agrees(wheel, method):
    c, p = both(wheel, steps=30, options=SimOptions(method=method, record=False))
    assert c.n_steps == 30
    assert_same_walk(c, p)


@needs_core
def test_bolt_batch_agrees_touchdowns_falls_and_reasons():
    """Bolt (5 joints, a fall frame): touchdowns, scuffs and falls from random starts."""
    b0 = Biped.from_urdf("bolt")
    bolt = Biped.from_urdf("bolt", spec=replace(b0.spec, guard=replace(b0.spec.guard, behind="ignore", fall_height=0.05)))
    c0, x = bolt.default_state()
    X = x + np.random.default_rng(3).normal(0.0, 0.3, (32, 10))
    opt = SimOptions(record=False)
    C = simulate_batch(bolt, None, X, contacts=c0, steps=3, t_max=1.5, options=opt.but(engine="compiled"))
    P = simulate_batch(bolt, None, X, contacts=c0, steps=3, t_max=1.5, options=opt.but(engine="python"))
    assert sum(t.n_steps for t in C) >= 2 and {t.status for t in C} >= {"fell"}
    for c, p in zip(C, P):
        assert_same_walk(c, p, tol=1e-11)


@needs_core
@pytest.mark.parametrize(
    ("x0", "words"),
    [([0.3, -0.3, -1.5, 0.5], "invalid impact"), ([0.1, -0.1, -0.8, -2.0], "hip fell below"), ([0.0, 0.0, 0.0, 0.0], "hip fell below")],
)
def test_compass_end_reasons_agree(compass, x0, words):
    c, p = both(compass, np.array(x0), steps=3, options=SimOptions(record=False))
    assert words in c.reason
    assert_same_walk(c, p)


@needs_core
def test_fall_behind_and_end_of_time_agree(compass):
    bolt = Biped.from_urdf("bolt")
    c, p = both(bolt, steps=1, options=SimOptions(record=False))
    assert c.status == "fell" and "hit the ground behind the stance point" in c.reason
    assert_same_walk(c, p)
    np.testing.assert_allclose(c.q[-1], p.q[-1], atol=1e-11)
    c, p = both(compass, COMPASS_X0, steps=50, t_max=1.7, options=SimOptions(record=False))
    assert c.reason == p.reason == "reached t_max = 1.7 s"
    assert_same_walk(c, p)


@needs_core
def test_batched_equals_single_bit_for_bit(compass):
    rng = np.random.default_rng(0)
    X = COMPASS_X0 + rng.normal(0.0, 0.005, (16, 4))
    opt = SimOptions(record=False, engine="compiled")
    batch = simulate_batch(compass, None, X, steps=10, options=opt)
    for x, tb in zip(X, batch):
        ts = simulate(compass, None, x, steps=10, options=opt)
        assert (ts.status, ts.reason) == (tb.status, tb.reason)
        np.testing.assert_array_equal(np.array([e.x_post for e in ts.events]), np.array([e.x_post for e in tb.events]))
        np.testing.assert_array_equal(ts.q, tb.q)


class _PythonLaw(Controller):
    def torque(self, t, q, v, phase):
        return np.zeros_like(v)


@needs_core
def test_a_python_controller_runs_on_the_python_engine(compass):
    law = _PythonLaw()
    assert law.compiled(compass) is None
    with pytest.raises(PinbipedError, match="_PythonLaw has no compiled form"):
        simulate(compass, law, COMPASS_X0, steps=1, options=SimOptions(engine="compiled"))
    auto = simulate(compass, law, COMPASS_X0, steps=3, options=SimOptions(record=False))
    passive = simulate(compass, None, COMPASS_X0, steps=3, options=SimOptions(record=False, engine="python"))
    np.testing.assert_array_equal(auto.events[-1].x_post, passive.events[-1].x_post)


def test_engine_option_is_validated():
    with pytest.raises(PinbipedError, match="unknown engine 'fast'"):
        SimOptions(engine="fast")


@needs_core
@pytest.mark.parametrize("params", [{}, {"coupled": True}, {"coupled": True, "zeta": 2.0}], ids=["printed", "coupled", "energy-tracking"])
def test_vpdw_compiled_agrees(compass_level, params):
    from pinbiped.controllers.vpdw import VPDW, VPDWParams

    ctrl = VPDW(compass_level, VPDWParams(**params))
    assert ctrl.compiled(compass_level) is not None
    c, p = both(
        compass_level, ctrl.initial_state(), ctrl, contact=ctrl.initial_contact(), steps=6, options=SimOptions(rtol=1e-11, atol=1e-11)
    )
    assert c.n_steps == 6
    # the stiff hip PD loop (kp = 2500) turns the step sizes' 1e-8 relative differences into ~1e-10
    assert_same_walk(c, p, tol=2e-9)
    np.testing.assert_allclose(c.tau[-1], p.tau[-1], atol=1e-7)


@needs_core
def test_vpdw_singular_law_and_per_robot_params_agree(compass_level):
    from pinbiped.controllers.vpdw import VPDW, VPDWParams

    ctrl = VPDW(compass_level, VPDWParams())
    c, p = both(compass_level, np.array([-0.2, 0.2, 0.0, 0.0]), ctrl, steps=2)
    assert c.status == "error" and c.reason == p.reason and "singular" in c.reason
    many = VPDW(compass_level, [VPDWParams(theta_h=0.38), VPDWParams(zeta=1.0, coupled=True)])
    X = np.array([many.initial_state(0), many.initial_state(1)])
    opt = SimOptions(record=False)
    C = simulate_batch(compass_level, many, X, contacts=many.initial_contact(), steps=4, options=opt.but(engine="compiled"))
    P = simulate_batch(compass_level, many, X, contacts=many.initial_contact(), steps=4, options=opt.but(engine="python"))
    assert [t.n_steps for t in C] == [4, 4]
    for a, b in zip(C, P):  # kp = 2500 amplifies rounding: the touchdown impulse (7.5 N s) differs by 2.1e-9 here
        assert_same_walk(a, b, tol=5e-9)


@needs_core
def test_ilc_plant_trials_compiled_agree(kneed):
    from pinbiped.controllers.ilc_plant import PDPlant, plant_options

    plant = PDPlant(kneed, [20.0] * 5, [6.0] * 5, 0.4, 80)
    ref = PDPlant(kneed, [20.0] * 5, [6.0] * 5, 0.4, 80, options=plant_options(0.4, 80).but(engine="python"))
    x0 = np.array([0.0, -0.12, 0.12, -0.12, -0.12, 0.0, 2.5, 0.1, 4.5, -2.5])
    U = np.random.default_rng(5).normal(0.0, 2.0, (3, 81, 5))
    U[2] *= 1e6  # blows up: status 'nan' on both
    for u in U:
        a, b = plant.run(x0, u), ref.run(x0, u)
        assert a.status == b.status and plant.sub == ref.sub
        np.testing.assert_allclose(a.y, b.y, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.dy, b.dy, rtol=0, atol=1e-10)
        if a.status != "nan":  # the records made in C++: heights, the touchdown at t1
            np.testing.assert_allclose(a.toe, b.toe, rtol=0, atol=1e-12)
            np.testing.assert_allclose(a.step, b.step, rtol=0, atol=1e-12)
            np.testing.assert_allclose(a.dy_post, b.dy_post, rtol=0, atol=1e-10)
            assert abs(a.liftoff - b.liftoff) <= 1e-10
    assert a.status == "nan"
    A, B = plant.run_batch(x0, U[:2]), ref.run_batch(x0, U[:2])
    for a, b in zip(A, B):
        assert a.status == b.status
        np.testing.assert_allclose(a.y_post, b.y_post, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.dy, b.dy, rtol=0, atol=1e-10)


@needs_core
def test_ilc_plant_doubles_its_substeps_where_the_python_plant_does(kneed):
    """Stiff PD gains: RK4 with one step per sample does not damp the loop's fast modes, and the
    C++ check (Eigen's eigenvalues) doubles the substeps to the same count as the Python one
    (numpy's), with the same trial to rounding."""
    from pinbiped.controllers.ilc_plant import PDPlant, plant_options

    plant = PDPlant(kneed, [400.0] * 5, [40.0] * 5, 0.4, 80)
    ref = PDPlant(kneed, [400.0] * 5, [40.0] * 5, 0.4, 80, options=plant_options(0.4, 80).but(engine="python"))
    x0 = np.array([0.0, -0.12, 0.12, -0.12, -0.12, 0.0, 2.5, 0.1, 4.5, -2.5])
    u = np.random.default_rng(5).normal(0.0, 2.0, (81, 5))
    a, b = plant.run(x0, u), ref.run(x0, u)
    assert plant.sub == ref.sub > 1
    assert a.status == b.status == "ok"
    np.testing.assert_allclose(a.y_post, b.y_post, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.toe, b.toe, rtol=0, atol=1e-12)


@needs_core
def test_ilc_mode_check_beside_the_trial_decides_as_the_check_after_it(kneed):
    """With a core to spare the first trial's modes are checked on it while the trial runs (a
    helper follows the rows as they are written); with none, after it. Stiff gains (the doubling
    happens) and soft ones, one trial and two, one thread to three: the same substeps and the same
    trials bit for bit, and a blown-up first trial doubles to the cap on every path."""
    from pinbiped.controllers.ilc_plant import MAX_SUBSTEPS, RK4_DECAY, PDPlant

    ext = core.extension()
    x0 = np.array([0.0, -0.12, 0.12, -0.12, -0.12, 0.0, 2.5, 0.1, 4.5, -2.5])
    rng = np.random.default_rng(5)
    for kp, kd, scale, expect in ((400.0, 40.0, 2.0, None), (20.0, 6.0, 2.0, 1), (20.0, 6.0, 1e6, MAX_SUBSTEPS)):
        plant = PDPlant(kneed, [kp] * 5, [kd] * 5, 0.4, 80)
        ubars = [rng.normal(0.0, scale, (81, 5)) for _ in range(2)]
        X0 = np.repeat(x0[:, None], 2, axis=1)
        args = (plant.Pinv, plant._d, plant._kp_c, plant._K, 0.4, 1, MAX_SUBSTEPS)
        for B in (1, 2):
            runs = [ext.plant_trials(core._robot(kneed), 0, X0[:, :B], ubars[:B], *args, B == 1, RK4_DECAY, 4, T) for T in (1, 2, 3)]
            subs = {sub for sub, _ in runs}
            assert len(subs) == 1, (kp, B, subs)
            if expect is not None:
                assert subs == {expect}
            else:
                assert subs.pop() > 1
            for _, rows in runs[1:]:
                for a, b in zip(rows, runs[0][1]):
                    assert np.array_equal(a[0], b[0], equal_nan=True) and np.array_equal(a[1], b[1], equal_nan=True) and a[-1] == b[-1]


@needs_core
def test_compiled_batches_reuse_their_threads_and_data_and_survive_a_fork(compass):
    """The core keeps its helper threads and Pinocchio data between calls: the same batch twice
    gives the same walks bit for bit, and a process forked after it (a sweep's pool) starts helpers
    of its own and walks the same batch (it would hang on the parent's, which it does not have)."""
    import multiprocessing

    q, v = compass.from_view(0, COMPASS_X0)
    X = np.repeat(np.concatenate((q, v))[:, None], 4, axis=1) + np.linspace(0.0, 0.01, 4)
    opt = SimOptions(record=False)
    first = [tr.events[-1].x_post for tr in core.compiled_walk(compass, None, X, [0] * 4, 5, np.inf, opt, None, threads=2)]
    again = [tr.events[-1].x_post for tr in core.compiled_walk(compass, None, X, [0] * 4, 5, np.inf, opt, None, threads=2)]
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    ctx = multiprocessing.get_context("fork")
    out = ctx.Queue()
    child = ctx.Process(target=_walk_in_child, args=(compass, X, out))
    child.start()
    child.join(timeout=60)
    if child.is_alive():
        child.kill()
        pytest.fail("a forked process hung on the compiled core's threads")
    got = out.get(timeout=5)
    assert all(np.array_equal(a, b) for a, b in zip(first, got))


def _walk_in_child(compass, X, out):
    trs = core.compiled_walk(compass, None, X, [0] * 4, 5, np.inf, SimOptions(record=False), None, threads=2)
    out.put([tr.events[-1].x_post for tr in trs])


@needs_core
def test_the_core_counts_the_python_engines_dynamics_evaluations(compass):
    """The benchmarks' floor counts the compiled walk's dynamics evaluations: the same count as the
    Python engine's calls of its dynamics over the same walk (same integrator and step control)."""
    from pinbiped.dynamics import forward_dynamics

    calls = [0]

    def counting(*a):
        calls[0] += 1
        return forward_dynamics(*a)

    opt = SimOptions(rtol=3e-9, atol=3e-9, record=False)
    simulate(compass, x0=COMPASS_X0, steps=20, options=opt.but(engine="python"), dynamics=counting)
    q, v = compass.from_view(0, COMPASS_X0)
    evals = []
    (tr,) = core.compiled_walk(compass, None, np.concatenate((q, v))[:, None], [0], 20, np.inf, opt, None, evaluations=evals)
    assert tr.n_steps == 20 and evals == [calls[0]]
    assert 100 < calls[0] / 20 < 200  # DOP853's 12 evaluations per step, about 12 steps per walking step


@needs_core
@pytest.mark.parametrize("name", ["compass", "bolt"])
def test_the_aba_flow_for_large_robots_walks_the_crba_gait(name, monkeypatch):
    """Robots of ABA_FROM_NV joints or more are walked with ABA (world convention) instead of CRBA +
    Cholesky: forced on small robots here, the same walk to rounding."""
    opt = SimOptions(engine="compiled")
    crba = Biped.from_urdf(name)
    x0 = crba.default_state()[1]
    ref = simulate(crba, x0=x0, steps=10, options=opt)
    monkeypatch.setattr(core, "ABA_FROM_NV", 1)
    aba = Biped.from_urdf(name)  # packed anew, with the ABA flow
    tr = simulate(aba, x0=x0, steps=10, options=opt)
    assert ref.n_steps == (10 if name == "compass" else 0)  # Bolt falls from rest: the fall is compared
    assert_same_walk(tr, ref, tol=1e-11)
    assert len(tr.t) == len(ref.t)
    np.testing.assert_allclose(tr.q[-1], ref.q[-1], rtol=0, atol=1e-10)
    np.testing.assert_allclose(tr.v[-1], ref.v[-1], rtol=0, atol=1e-9)


# ------------------------------------------------------------------ the DGF tracker (Hao et al.)
@pytest.fixture(scope="module")
def dgf_plan():
    """The paper's plan (Eqs. 38-41) on Hao's compass, as ``run_plan`` / ``pinbiped plan dgf compass`` builds it."""
    from pinbiped.controllers.dgf import GeneratingFunctions, holding_input, linearize, paper_spec, plan

    biped = Biped.from_urdf("compass", slope=0.0, gravity=9.8)
    spec = paper_spec()
    u_eq = holding_input(biped, 0)
    A, B = linearize(biped, 0, u_eq=u_eq)
    gf = GeneratingFunctions(A, B, np.diag(spec.Q), np.diag(spec.R), max(s.duration for s in spec.steps))
    return biped, spec, gf, plan(biped, spec.x_start, list(spec.steps)), u_eq


def _tracker(dgf_plan, cls=None, **kw):
    from pinbiped.controllers.dgf import DGFTracker

    biped, spec, gf, planned, u_eq = dgf_plan
    return (cls or DGFTracker)(biped, gf, planned, spec.Kp, spec.Kd, u_eq=u_eq, **kw)


def _walk_plan(dgf_plan, tracker, engine):
    biped, spec, _, planned, _ = dgf_plan
    opt = SimOptions(max_step=5e-3, engine=engine)  # run_plan's options
    return simulate(biped, tracker, spec.x_start, contact=0, steps=len(spec.steps), t_max=planned[-1].tf, options=opt)


# The PD loop is stiff, but run_plan's max_step = 5 ms caps nearly every step (the error control
# would take longer ones), so both engines take the same steps and only the arithmetic's rounding
# separates them (CRBA + Cholesky in C++, ABA in Python). Measured over the 7-step plan: touchdown
# times and post-impact states within 9.9e-15 (plan), 6.2e-15 (replan), 2.4e-13 (no window), the
# planned-switch steps 1.1e-15; 1e-11 leaves a margin of 40x. (A window touchdown's time into the step
# is the window itself on both engines: te - t_start rounded to 1 ulp below it once rejected the
# compiled replan walk's fifth touchdown, and the robot fell.)
DGF_TOL = 1e-11


@needs_core
@pytest.mark.parametrize("replan", [False, True], ids=["plan", "replan"])
def test_dgf_tracker_compiled_agrees_with_the_python_engine(dgf_plan, replan):
    """The paper's 7-step plan tracked on the compass: every touchdown time and post-impact state,
    the statuses and reasons, the final state and torque of both engines agree; with ``replan`` each
    step's reference starts from the measured post-impact state (kept per robot inside the C++ walk),
    and the controller heard of the same touchdowns on both paths."""
    tc, tp = _tracker(dgf_plan, replan=replan), _tracker(dgf_plan, replan=replan)
    assert tc.compiled(dgf_plan[0]) is not None
    c, p = _walk_plan(dgf_plan, tc, "compiled"), _walk_plan(dgf_plan, tp, "python")
    assert c.status == "ok" and c.n_steps == 6 and c.reason == p.reason == f"reached t_max = {dgf_plan[3][-1].tf} s"  # the stop never lands
    assert_same_walk(c, p, tol=DGF_TOL)
    np.testing.assert_allclose(c.q[-1], p.q[-1], atol=DGF_TOL)
    np.testing.assert_allclose(c.v[-1], p.v[-1], atol=DGF_TOL)
    np.testing.assert_allclose(c.tau[-1], p.tau[-1], atol=1e-6)
    assert sorted(tc.x0) == sorted(tp.x0) == [(0, k) for k in range(1, 7)]
    for key in tp.x0:
        np.testing.assert_allclose(tc.x0[key], tp.x0[key], atol=DGF_TOL)
    if replan:  # the measured starts differ from the plan's: replanning changed the walk
        plain = _walk_plan(dgf_plan, _tracker(dgf_plan), "compiled")
        assert max(abs(a.t - b.t) for a, b in zip(c.events, plain.events)) > 1e-4


@needs_core
def test_dgf_touchdown_window_rule_is_the_python_engines(dgf_plan):
    """The replanned walk dips the swing foot below the ground before the window opens (0.98 of the
    planned step time): those crossings are scuffing, and the foot, still below the ground when the
    window opens, touches down right then (steps 2, 3, 5, 6: their durations are the window). Without
    a window (a subclass returning None: the spec's guard) both engines touch down at the dip instead."""
    from pinbiped.controllers.dgf import DGFTracker

    biped, _, _, planned, _ = dgf_plan
    c = _walk_plan(dgf_plan, _tracker(dgf_plan, replan=True), "compiled")
    durations = np.diff([0.0] + [e.t for e in c.events])
    window = np.array([0.98 * (st.tf - st.t0) for st in planned[:6]])
    at_window = np.flatnonzero(np.abs(durations - window) <= 1e-12)
    assert at_window.tolist() == [1, 2, 4, 5]
    for k in at_window:  # the swing foot was below the ground before the window opened
        idx = np.flatnonzero(c.step == k)
        s = c.t[idx] - c.t[idx[0]]
        h = biped.contacts[int(c.contact[idx[0]])].point_heights(c.q[idx].T)[0]
        assert h[(s > 0.3 * window[k]) & (s < window[k])].min() < -2e-5

    class NoWindow(DGFTracker):
        def touchdown_window(self, robot, step):
            return None

    a, b = (_walk_plan(dgf_plan, _tracker(dgf_plan, NoWindow, replan=True), e) for e in ("compiled", "python"))
    assert_same_walk(a, b, tol=DGF_TOL)
    assert a.events[1].t - a.events[0].t < window[1] - 0.1  # the dip of step 2 lands early


@needs_core
def test_dgf_singular_eq21_ends_the_run_alike(dgf_plan):
    """An uncontrollable problem (B = 0: Z3f - Z3b = 0) makes Eq. 21 singular: both engines end the
    run with status 'error' and the kernel's reason (the controller's ``explain``)."""
    from pinbiped.controllers.dgf import DGFTracker, GeneratingFunctions

    biped, spec, gf, planned, _ = dgf_plan
    bad = GeneratingFunctions(gf.A, np.zeros_like(gf.B), gf.Q, gf.R, gf.T, n_grid=101)
    c, p = (_walk_plan(dgf_plan, DGFTracker(biped, bad, planned, spec.Kp, spec.Kd), e) for e in ("compiled", "python"))
    assert c.status == p.status == "error" and c.reason == p.reason and "singular" in c.reason


@needs_core
@pytest.mark.parametrize("replan", [False, True], ids=["plan", "replan"])
def test_dgf_planned_switch_steps_compiled_agree(dgf_plan, replan):
    """``--switch planned`` (``track_at_planned_times``): each step tracked alone for its planned time,
    never landing (its window is inf), on both engines alike; with ``replan`` from the tracker's
    measured start of that step."""
    from pinbiped.controllers.dgf import _StepOfPlan

    biped, _, _, planned, _ = dgf_plan
    tracker = _tracker(dgf_plan, replan=replan)
    for k in (0, 3, 6):
        st = planned[k]
        if replan:
            tracker.x0[(0, k)] = st.x0 + 0.01
        one = _StepOfPlan(tracker, k)
        assert one.compiled(biped) is not None
        opt = SimOptions(max_step=5e-3)
        c, p = (
            simulate(biped, one, st.x0, contact=st.contact, steps=1, t_max=st.tf - st.t0, options=opt.but(engine=e))
            for e in ("compiled", "python")
        )
        assert c.n_steps == p.n_steps == 0 and c.reason == p.reason and c.status == "ok"
        np.testing.assert_allclose(c.q[-1], p.q[-1], atol=DGF_TOL)
        np.testing.assert_allclose(c.v[-1], p.v[-1], atol=DGF_TOL)
        np.testing.assert_allclose(c.tau, p.tau, atol=1e-8)


@needs_core
def test_dgf_replan_memory_is_per_robot_in_a_batch(dgf_plan):
    """Three robots from different starts, replanning: each keeps its own measured post-impact states
    inside the C++ walk (their touchdowns differ), every one equal to the Python engine's."""
    biped, _, _, planned, _ = dgf_plan
    X = np.zeros((3, 4))
    X[1, 2:], X[2, 2:] = [0.05, -0.05], [-0.05, 0.08]
    opt = SimOptions(max_step=5e-3)
    C, P = (
        simulate_batch(biped, _tracker(dgf_plan, replan=True), X, steps=7, t_max=planned[-1].tf, options=opt.but(engine=e))
        for e in ("compiled", "python")
    )
    assert len({round(t.events[0].t, 6) for t in C}) == 3  # different walks
    for c, p in zip(C, P):
        assert c.n_steps == 6
        assert_same_walk(c, p, tol=DGF_TOL)


def test_a_controller_missing_a_hook_is_refused_at_entry_not_mid_walk(compass):
    """A duck-typed law with torque, on_impact and explain only: the engines also call compiled,
    touchdown_window and has_touchdown_window, so simulate refuses it up front and names them."""

    class Bare:
        def torque(self, t, q, v, phase):
            return np.zeros_like(q)

        def on_impact(self, robot, event):
            pass

        def explain(self, robot):
            return None

    for engine in ("auto", "python"):
        with pytest.raises(PinbipedError, match="no touchdown_window, initial_state, initial_contact, compiled, has_touchdown_window"):
            simulate(compass, Bare(), COMPASS_X0, steps=1, options=SimOptions(engine=engine))


def test_ilc_plant_engine_compiled_refuses_without_the_core(kneed, monkeypatch):
    """engine = 'compiled' on the ILC plant never falls back to the Python plant."""
    from pinbiped.controllers.ilc_plant import PDPlant, plant_options

    plant = PDPlant(kneed, [20.0] * 5, [6.0] * 5, 0.4, 80, options=plant_options(0.4, 80).but(engine="compiled"))
    monkeypatch.setattr(core, "available", lambda: False)
    x0 = np.array([0.0, -0.12, 0.12, -0.12, -0.12, 0.0, 2.5, 0.1, 4.5, -2.5])
    with pytest.raises(PinbipedError, match="engine='compiled'"):
        plant.run(x0, np.zeros((81, 5)))
    auto = PDPlant(kneed, [20.0] * 5, [6.0] * 5, 0.4, 80).run(x0, np.zeros((81, 5)))  # 'auto' runs the Python plant
    ref = PDPlant(kneed, [20.0] * 5, [6.0] * 5, 0.4, 80, options=plant_options(0.4, 80).but(engine="python")).run(x0, np.zeros((81, 5)))
    assert np.array_equal(auto.y, ref.y) and auto.status == ref.status
