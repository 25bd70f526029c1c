"""The walking plane and the forward direction of a robot, read from its legs.

A biped's lateral axis is the line between its mirrored links (left and right hips, knees, feet:
``sides.mirror_pairs``), not a vote of all its joint axes (a humanoid's fingers and wrists would
outvote its few leg joints). Forward is where the knees bend away from (a knee, a leg joint with a
stop at its straight pose, flexes its foot backwards) or, without knees, where the feet point (a
foot's geometry reaches further ahead of its ankle than behind). Each function says how it decided,
for ``pinbiped check``.
"""

from __future__ import annotations

import math

import numpy as np

from .feet import link_points
from .sides import mirror_pairs

_APART = 1e-3  # [m] mirrored links closer than this say nothing about the lateral axis
_STRAIGHT = 0.15  # [rad] a leg joint's stop this close to 0 is its straight pose (a knee)
_AGREE = 0.9  # cosine with the mean lateral direction a pair needs to count as agreeing


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def lateral_axis(robot, poses: dict[str, np.ndarray]) -> tuple[np.ndarray | None, str]:
    """The unit lateral axis (left minus right) from the mirrored links' positions in the zero pose,
    or None when no pair of mirrored links stands apart (a planar model drawn with both legs on one
    line). Returns (axis, how it was decided)."""
    names = {link.name for link in robot.links if link.name in poses}
    pairs = []
    for a, b in mirror_pairs(names):
        d = poses[a][:3, 3] - poses[b][:3, 3]
        if np.linalg.norm(d) > _APART:
            pairs.append((a, b, d))
    if not pairs:
        return None, "no mirrored links stand apart"
    a0, b0, ref = max(pairs, key=lambda p: np.linalg.norm(p[2]))
    total = sum((np.sign(d @ ref) or 1.0) * d for _, _, d in pairs)
    axis = _unit(total)
    agree = [p for p in pairs if abs(_unit(p[2]) @ axis) >= _AGREE]
    if 2 * len(agree) <= len(pairs):
        return None, f"mirrored links disagree on the lateral axis ({len(agree)} of {len(pairs)} pairs agree)"
    return axis, f"lateral axis from {len(agree)} mirrored link pairs (e.g. {a0} / {b0})"


def _subtree(robot, link: str) -> list[str]:
    out, todo = [], [link]
    while todo:
        n = todo.pop()
        out.append(n)
        todo += [j.child for j in robot.joints if j.parent == n]
    return out


def _ancestors(robot, link: str) -> set[str]:
    parent = {j.child: j for j in robot.joints}
    out = set()
    while link in parent:
        out.add(parent[link].name)
        link = parent[link].parent
    return out


def straight_stop(j) -> float | None:
    """A joint's stop at its straight pose [rad]: a limit within _STRAIGHT of 0 with more than 0.5
    rad of room on its other side (a knee's), or None."""
    lim = j.limit
    if j.type not in ("revolute", "continuous") or lim is None:
        return None
    lo = -math.inf if lim.lower is None else float(lim.lower)
    hi = math.inf if lim.upper is None else float(lim.upper)
    if abs(lo) < _STRAIGHT and hi - lo > 0.5:
        return lo
    if abs(hi) < _STRAIGHT and hi - lo > 0.5:
        return hi
    return None


def knee_flexions(robot, poses: dict[str, np.ndarray], axis_of, feet: list[str]) -> list[tuple[str, np.ndarray]]:
    """(joint, displacement of its leg's lowest link origin per radian of flexion) for each joint
    above a foot with a stop at 0 and room on one side only (a knee, or an ankle's pitch), in the
    file's frame (an elbow also bends one way, but it is on no leg)."""
    on_legs = set().union(*(_ancestors(robot, f) for f in feet)) if feet else set()
    out = []
    for j in robot.joints:
        if j.name not in on_legs:
            continue
        stop = straight_stop(j)
        if stop is None:
            continue
        lower = j.limit.lower
        side = 1.0 if lower is not None and stop == float(lower) else -1.0  # the free side: above a lower stop
        links = {lk.name: lk for lk in robot.links}
        below = [p for n in _subtree(robot, j.child) for p in (poses[n][:3, 3], *link_points(links[n], poses[n]))]
        lowest = min(below, key=lambda p: p[2])
        o = poses[j.child][:3, 3]
        a = poses[j.child][:3, :3] @ axis_of(j)
        d = side * np.cross(a, lowest - o)
        if np.linalg.norm(d) > 1e-6:
            out.append((j.name, d))
    return out


_FRONT, _BACK = ("toe", "front", "forward", "fore"), ("heel", "rear", "back", "hind")


def _named_ends(robot, poses, feet: list[str]) -> list[np.ndarray]:
    """For each foot, its links named like a toe minus those named like a heel (a foot drawn with
    front and rear contact points)."""
    out = []
    for f in feet:
        names = _subtree(robot, f)
        front = [poses[n][:3, 3] for n in names if any(w in n.lower() for w in _FRONT)]
        back = [poses[n][:3, 3] for n in names if any(w in n.lower() for w in _BACK)]
        if front and back:
            out.append(np.mean(front, axis=0) - np.mean(back, axis=0))
    return out


def forward_hint(
    robot, poses, axis_of, feet: list[str], foot_reach: list[np.ndarray], normal: np.ndarray, up: np.ndarray
) -> tuple[np.ndarray | None, str]:
    """The forward direction in the plane (normal, up), from the flexion of the knees above ``feet`` (the foot moves back
    as a knee bends), else from ``foot_reach`` (each foot's geometry centre minus its ankle), else
    None. Returns (unit vector or None, how it was decided)."""
    x_plane = np.cross(normal, up)

    def along(vs) -> float:
        return float(sum(v @ x_plane for v in vs))

    knees = knee_flexions(robot, poses, axis_of, feet)
    s = along([-d for _, d in knees])
    if abs(s) > 1e-6:
        names = ", ".join(n for n, _ in knees[:2])
        return (x_plane if s > 0 else -x_plane), f"forward: the knees ({names}) bend the feet back"
    s = along(_named_ends(robot, poses, feet))
    if abs(s) > 1e-6:
        return (x_plane if s > 0 else -x_plane), "forward: the feet's toe/front links lie that way from their heel/rear links"
    s = along(foot_reach)
    if abs(s) > 1e-4:
        return (x_plane if s > 0 else -x_plane), "forward: the feet point that way (toe ahead of the ankle)"
    return None, "forward: nothing tells (no knee stop, symmetric feet): the file's x kept"
