"""The robot drawn from its own model: per URDF link, segments from the link's frame origin to the
origins of its child joints (and fixed child links such as feet), a sphere per point mass sized by
mass, markers at contacts. Poses are world poses along the whole walk (the stance point advances;
the slope tilts the ground), so nothing jumps at a touchdown."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..robot import Biped
from ..trajectory import Trajectory


@dataclass(frozen=True)
class LinkDrawing:
    """What is drawn rigidly with one URDF link, in that link's frame [m].

    segments: (start, end) points; masses: (point, mass [kg]); contact: the link is a contact point.
    """

    name: str
    segments: tuple[tuple[np.ndarray, np.ndarray], ...]
    masses: tuple[tuple[np.ndarray, float], ...]
    contact: bool


def link_drawings(biped: Biped, urdf) -> list[LinkDrawing]:
    """Stick geometry of every URDF link (from the parsed yourdfpy URDF)."""
    out = []
    for link in urdf.robot.links:
        segs = []
        for j in urdf.robot.joints:
            if j.parent != link.name:
                continue
            end = np.asarray(j.origin if j.origin is not None else np.eye(4))[:3, 3]
            if np.linalg.norm(end) > 1e-9:
                segs.append((np.zeros(3), end.copy()))
        masses = []
        if link.inertial is not None and link.inertial.mass and link.inertial.mass > 0:
            o = link.inertial.origin if link.inertial.origin is not None else np.eye(4)
            masses.append((np.asarray(o)[:3, 3].copy(), float(link.inertial.mass)))
        out.append(LinkDrawing(link.name, tuple(segs), tuple(masses), link.name in biped.spec.contacts))
    return out


def world_from_ground(slope: float, stance_x: float) -> np.ndarray:
    """4x4 pose of the stance contact's frame in the world: the ground tilted down toward +x."""
    c, s = np.cos(slope), np.sin(slope)
    T = np.eye(4)
    T[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    T[:3, 3] = T[:3, :3] @ np.array([stance_x, 0.0, 0.0])
    return T


def link_poses(biped: Biped, contact: int, q: np.ndarray, stance_x: float) -> dict[str, np.ndarray]:
    """World 4x4 pose of every URDF link frame for pinned state q."""
    cm = biped.contacts[contact]
    pin.framesForwardKinematics(cm.model, cm.data, q)
    base = world_from_ground(biped.slope, stance_x)
    return {name: base @ cm.data.oMf[cm.model.getFrameId(name, pin.BODY)].homogeneous for name in biped.links}


def resample(traj: Trajectory, times: np.ndarray) -> list[tuple[int, np.ndarray, float]]:
    """(contact, q, stance_x) at each time, cubic Hermite in (q, v) within the sample intervals.

    At a touchdown (two samples at one time) a frame before it uses the pre-impact side.
    """
    t = traj.t
    out = []
    for tau in times:
        i = int(np.searchsorted(t, tau, side="right")) - 1
        i = min(max(i, 0), len(t) - 2)
        while i + 1 < len(t) and t[i + 1] == t[i]:  # skip the pre sample of a touchdown
            i += 1
        if i + 1 >= len(t):
            out.append((int(traj.contact[-1]), traj.q[-1].copy(), float(traj.stance_x[-1])))
            continue
        t0, t1 = t[i], t[i + 1]
        h = t1 - t0
        s = np.clip((tau - t0) / h, 0.0, 1.0) if h > 0 else 0.0
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        q = h00 * traj.q[i] + h10 * h * traj.v[i] + h01 * traj.q[i + 1] + h11 * h * traj.v[i + 1]
        out.append((int(traj.contact[i]), q, float(traj.stance_x[i])))
    return out
