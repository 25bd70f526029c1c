"""A kneed compass written in another toolchain's style (masses on welded links, no inertia
tensors, a prismatic base chain, knee limits lower="0") walks passively with its knees from
``pinbiped init`` plus one spec line declaring the lockable knees."""

import itertools

import foreign_urdf as F
import numpy as np

from pinbiped import Biped, simulate
from pinbiped.cli import main
from pinbiped.poincare import find_fixed_point


def _knee_angles(b, tr):
    """URDF-sense knee angles (rows: samples; columns: left, right)."""
    L = b.locks
    out = np.empty((len(tr.t), 2))
    for c in np.unique(tr.contact):
        sel = tr.contact == c
        for k in range(2):
            out[sel, k] = L.sign[c][k] * tr.q[sel, L.q_index[c][k]]
    return out


def test_foreign_kneed_compass_walks_passively_with_its_knees(tmp_path, capsys):
    """init finds the knees (URDF limit 0), writes them lockable into the spec and the passive kneed
    gait as the start state; the robot walks 30 steps from that start with no edit: a knee strike
    each step, no hyperextension, the stance knee never folding; the start is the stable gait's fixed
    point (one step maps it onto itself)."""
    urdf = tmp_path / "kneed.urdf"
    urdf.write_text(F.kneed_compass(mH=10.0, mT=2.5, mS=2.5, lT=0.5, lS=0.5, aT=0.25, aS=0.25, knee_lower=0.0))
    assert main(["init", str(urdf)]) == 0
    assert "knees left_knee, right_knee lockable" in capsys.readouterr().err
    spec = urdf.with_suffix(".toml").read_text()
    assert "[lockable]\nleft_knee = 0.0\nright_knee = 0.0\n" in spec and "# knees (a URDF stop at the straight leg)" in spec
    b = Biped.from_urdf(urdf)
    assert b.locks.names == ("left_knee", "right_knee") and abs(b.mass - 20.0) < 1e-12
    walk = simulate(b, steps=30)
    assert walk.status == "ok" and walk.n_steps == 30
    assert sum(e.kind == "strike" for e in walk.joint_events) == 30
    knees = _knee_angles(b, walk)
    assert knees.min() >= -1e-12  # no hyperextension
    stance = np.where(np.isin(walk.contact, [0]), knees[:, 0], knees[:, 1])
    assert np.abs(stance).max() < 1e-12  # the stance knee never folds
    _, x0 = b.default_state()
    assert np.abs(walk.events[0].x_post - x0).max() < 1e-8  # init's start is the gait itself
    fp = find_fixed_point(b, None, x0, contact=walk.contact[0])
    assert fp.stable and np.abs(fp.multipliers).max() < 0.6 and np.abs(fp.x - x0).max() < 1e-8


def test_gait_search_finds_chens_gait_from_rough_guesses():
    """search_gait (the library's search init uses): straight-legged guesses well off the gait, run
    as a batch, then Newton from the first walkers: the bundled kneed walker's fixed point (as
    find_fixed_point finds it from the spec's start) to 1e-8; guesses that all fall: a FixedPointError."""
    import pytest

    from pinbiped.gait_search import search_gait
    from pinbiped.poincare import FixedPointError

    w = Biped.from_urdf("kneed_walker")
    _, x = w.default_state()
    X = []
    for da, s in itertools.product((0.04, -0.04), (0.7, 1.2)):
        g = x.copy()
        g[:4] += np.array([-da, -da, da, da])
        g[4:] *= s
        X.append(g)
    fp = search_gait(w, None, np.array(X), 0, steps=3, tries=2)
    ref = find_fixed_point(w, None, x, contact=0)
    assert fp.stable and np.abs(fp.x - ref.x).max() < 1e-8
    with pytest.raises(FixedPointError, match="none of 1 guesses"):
        search_gait(w, None, np.array([x * np.array([1, 1, 1, 1, -3, -3, -3, -3])]), 0, steps=3)
