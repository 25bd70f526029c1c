"""Single-support dynamics on the pinned models: ABA (batched with ``abaInParallel``), CRBA,
energies, centre of mass and the ground reaction at the stance contact."""

from __future__ import annotations

from functools import cache

import numpy as np
import pinocchio as pin

from .robot import Biped, ContactModel


def forward_dynamics(biped: Biped, dyn_class: np.ndarray | int, Q: np.ndarray, V: np.ndarray, TAU: np.ndarray, out: np.ndarray) -> None:
    """Joint accelerations [rad/s^2] of a batch into ``out``: columns of Q, V, TAU are robots.

    ``dyn_class`` is the dynamics class of each column (one int when all columns share it): one
    ``pinocchio.abaInParallel`` call per class present.
    """
    if isinstance(dyn_class, int):  # (the in-place overload mishandles one-row batches: nq = 1)
        out[:] = pin.abaInParallel(1, biped.pools[dyn_class], Q, V, TAU).reshape(out.shape)
        return
    for k in np.unique(dyn_class):
        cols = dyn_class == k
        out[:, cols] = pin.abaInParallel(1, biped.pools[int(k)], Q[:, cols], V[:, cols], TAU[:, cols]).reshape(V.shape[0], -1)


@cache
def lower_indices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the strict lower triangle of an n x n matrix (Pinocchio fills the upper one)."""
    return np.tril_indices(n, -1)


def symmetrize(M: np.ndarray) -> np.ndarray:
    """A copy of Pinocchio's upper-triangular M (or M⁻¹) made symmetric."""
    M = M.copy()
    lower = lower_indices(M.shape[0])
    M[lower] = M.T[lower]
    return M


def mass_matrix(cm: ContactModel, q: np.ndarray) -> np.ndarray:
    """Joint-space inertia matrix of the pinned model (CRBA), symmetric [kg m^2]."""
    return symmetrize(pin.crba(cm.model, cm.data, q))


def kinetic_energy(cm: ContactModel, q: np.ndarray, v: np.ndarray) -> float:
    """Kinetic energy [J]."""
    return float(pin.computeKineticEnergy(cm.model, cm.data, q, v))


def potential_energy(cm: ContactModel, q: np.ndarray) -> float:
    """Potential energy in the (slope-rotated) gravity field, zero at the stance contact [J]."""
    return float(pin.computePotentialEnergy(cm.model, cm.data, q))


def total_energy(cm: ContactModel, q: np.ndarray, v: np.ndarray) -> float:
    """Kinetic plus potential energy [J]."""
    return kinetic_energy(cm, q, v) + potential_energy(cm, q)


def center_of_mass(cm: ContactModel, q: np.ndarray) -> np.ndarray:
    """Centre of mass relative to the stance contact, world axes [m]."""
    return np.array(pin.centerOfMass(cm.model, cm.data, q))


def ground_reaction(cm: ContactModel, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Force of the ground on the robot at the stance contact, world (x, z) [N]: m (a_com - g)."""
    a = pin.aba(cm.model, cm.data, q, v, tau)
    pin.centerOfMass(cm.model, cm.data, q, v, a)
    mass = cm.data.mass[0]
    f = mass * (cm.data.acom[0] - cm.model.gravity.linear)
    return np.array([f[0], f[2]])
