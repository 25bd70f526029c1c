"""Virtual gravity: Asano & Luo's virtual passive dynamic walking in its general form, for any biped
whose joints all carry a torque (the stance ankle included: a flat foot's sole).

On ground of slope s the robot is driven by the joint torques

    τ(q) = g_s(q) − g_φ(q),

the generalised gravity of its pinned model on slope s minus the same on the virtual slope φ
(Pinocchio's ``computeGeneralizedGravity`` with both gravity vectors). The closed loop
M q̈ + C q̇ + g_s = τ is then exactly M q̈ + C q̇ + g_φ = 0: the robot's passive motion down φ, so
its passive limit cycle on φ becomes a powered gait on s (Asano & Luo's compass walks level ground
this way with ankle and hip torques; here every joint of any robot does). The stance-ankle torque
is the moment of the tilted gravity about the contact, M g (sin φ − sin s) z_G roughly: the ZMP
stays within a few centimetres of the contact for gentle φ, and ``pinbiped.metrics`` measures it.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from pinbiped import Biped, Controller, PinbipedError


def gravity_vector(g: float, slope: float) -> np.ndarray:
    """Gravity [m/s^2] for a ground sloping down toward +x by ``slope`` [rad] (the ground stays z = 0)."""
    return np.array([g * math.sin(slope), 0.0, -g * math.cos(slope)])


class VirtualGravity(Controller):
    """τ = g_s(q) − g_φ(q) on every pinned joint; ``phi``: the virtual slope [rad]."""

    def __init__(self, biped: Biped, phi: float):
        if not all(cm.actuated.all() for cm in biped.contacts):
            cm = biped.contacts[0]
            free = [cm.model.names[j] for j in range(1, cm.model.njoints) if not cm.actuated[cm.model.idx_vs[j]]]
            raise PinbipedError(
                f"virtual gravity needs a torque at every joint of {biped.name}; unactuated: {free} (a flat foot: "
                "`ankle_actuated = true` and its [soles] in the spec; a joint without a motor: lock it in [reduction])"
            )
        if not (math.isfinite(phi) and abs(phi) < math.pi / 2):
            raise PinbipedError(f"virtual slope phi must be a finite angle in (-pi/2, pi/2) rad, got {phi!r}")
        self.biped, self.phi = biped, float(phi)
        self._virtual = []
        for cm in biped.contacts:
            m = pin.Model(cm.model)
            m.gravity = pin.Motion(gravity_vector(biped.gravity, self.phi), np.zeros(3))
            self._virtual.append((m, m.createData()))

    def torque(self, t, q, v, phase):
        tau = np.empty_like(q)
        for j in range(q.shape[1]):
            c = int(phase.contact[j])
            m, d = self._virtual[c]
            qj = np.ascontiguousarray(q[:, j])
            tau[:, j] = self.biped.contacts[c].gravity_torque(qj) - pin.computeGeneralizedGravity(m, d, qj)
        return tau
