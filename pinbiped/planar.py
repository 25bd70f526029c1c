"""Planar kinematics read off a Pinocchio model: pitches are affine in q, points are sums of rotated
offsets. These give the relabel maps, the paper-coordinate views and batched guard heights."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .errors import PinbipedError

_TOL = 1e-9


def wrap(angle):
    """Angle(s) wrapped to [-pi, pi) [rad]."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


def pitch(rotation: np.ndarray) -> float:
    """Rotation about +y of a 3x3 rotation matrix that turns about y only [rad]."""
    return math.atan2(rotation[0, 2], rotation[0, 0])


def is_y_rotation(R: np.ndarray) -> bool:
    """Whether a rotation matrix turns about y only."""
    return abs(R[1, 1] - 1.0) <= _TOL and np.abs(R[1, [0, 2]]).max() <= _TOL and np.abs(R[[0, 2], 1]).max() <= _TOL


def check_planar(model: pin.Model, where: str, frames: list[str] = ()) -> None:
    """Every joint of ``model`` must be placed by a rotation about y (all axes stay parallel to the
    sagittal normal), and so must the named frames (contacts). Other frames (sensors, fixed
    decorations) may be turned any way: they carry no joint."""
    for j in range(1, model.njoints):
        if not is_y_rotation(model.jointPlacements[j].rotation):
            raise PinbipedError(f"{where}: joint '{model.names[j]}' is placed with a rotation off the sagittal plane")
    for name in frames:
        f = model.frames[model.getFrameId(name, pin.BODY)]
        if not is_y_rotation(f.placement.rotation):
            raise PinbipedError(f"{where}: frame '{name}' is turned off the sagittal plane")


def fit_affine_angles(model: pin.Model, angles, where: str) -> tuple[np.ndarray, np.ndarray]:
    """Fit angles(q) = P q + c for a function angles(q) -> (k,) known to be affine with integer P.

    P is read from unit perturbations, then checked at random configurations (error if not affine).
    """
    nq = model.nq
    q0 = np.zeros(nq)
    c = np.asarray(angles(q0), dtype=float)
    P = np.zeros((c.size, nq))
    for j in range(nq):
        e = np.zeros(nq)
        e[j] = 0.5
        P[:, j] = np.round(wrap(np.asarray(angles(e)) - c) / 0.5)
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = rng.uniform(-0.7, 0.7, nq)
        err = np.abs(wrap(np.asarray(angles(q)) - (P @ q + c))).max(initial=0.0)
        if err > 1e-9:
            raise PinbipedError(f"{where}: angle is not affine in the joint angles (error {err:.2e} rad)")
    return P, c


class PlanarPoints:
    """World (x, z) of a set of frames of a fixed-base planar model, for a batch of configurations.

    Each frame is a sum over the joints on its path of offsets rotated by that joint frame's pitch;
    the joint pitches are affine in q. ``positions(Q)`` with Q of shape (nq, B) returns x, z of
    shape (nframes, B): a handful of array operations, no per-robot Python.
    """

    def __init__(self, model: pin.Model, frame_ids: list[int], where: str):
        data = model.createData()

        def joint_pitches(q):
            pin.forwardKinematics(model, data, q)
            return [pitch(data.oMi[j].rotation) for j in range(model.njoints)]

        self.P, self.c = fit_affine_angles(model, joint_pitches, f"{where} joint pitches")
        nj = model.njoints
        A = np.zeros((len(frame_ids), nj))
        B = np.zeros((len(frame_ids), nj))
        for row, fid in enumerate(frame_ids):
            frame = model.frames[fid]
            j = frame.parentJoint
            t = frame.placement.translation
            A[row, j] += t[0]
            B[row, j] += t[2]
            while j > 0:
                parent = model.parents[j]
                t = model.jointPlacements[j].translation
                A[row, parent] += t[0]
                B[row, parent] += t[2]
                j = parent
        self.A, self.B = A, B

    def positions(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x, z [m] of the frames (rows) for configurations Q (nq, B)."""
        psi = self.P @ Q + self.c[:, None]
        cos, sin = np.cos(psi), np.sin(psi)
        return self.A @ cos + self.B @ sin, self.B @ cos - self.A @ sin

    def velocities(self, Q: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """dx/dt, dz/dt [m/s] of the frames (rows) for states (Q, V), each (nq, B)."""
        psi = self.P @ Q + self.c[:, None]
        rate = self.P @ V
        cr, sr = np.cos(psi) * rate, np.sin(psi) * rate
        return self.B @ cr - self.A @ sr, -(self.A @ cr + self.B @ sr)
