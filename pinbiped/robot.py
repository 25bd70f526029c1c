"""``Biped``: a URDF and its spec turned into Pinocchio models pinned at each contact.

For every contact c the URDF is re-rooted at c (``reroot``) and loaded twice: the pinned model (a
revolute "ankle" about y at the contact, single support: ABA/CRBA) and the extended model (the
same with the contact freed by a prismatic x, z pair, for impulses). Relabelling from the model
pinned at c to the one pinned at c' is derived from link pitches, which are affine in q.
"""

from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass, field, replace
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import validate
from .errors import PinbipedError
from .interrupts import import_holding_sigint
from .locks import JointLocks, joint_locks
from .planar import PlanarPoints, check_planar, fit_affine_angles, is_y_rotation, pitch, wrap
from .reroot import reroot
from .spec import RobotSpec, load_spec
from .urdf_read import build_model, load_urdf, read_urdf, urdf_xml

ANKLE = "root_joint"  # Pinocchio's name for the joint added at the contact
_VECTORS = ("q", "v", "tau", "a")  # a pinned model's joint vectors: (nq,) finite numbers each


def _floats(name: str, x) -> np.ndarray:
    """``x`` as a float array, or PinbipedError naming it (text, complex numbers, ragged lists)."""
    try:
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise PinbipedError(f"{name} must hold real numbers, got {type(x).__name__} {str(x)[:60]}") from None


def _joint_vectors(method):
    """``method``'s joint-vector arguments (q, v, tau, a; None passes) checked as (nq,) real numbers
    and made float arrays, else PinbipedError naming the argument (Pinocchio's own error for a list
    or a wrong length is a C++ signature dump). A float array of the right shape passes at once
    (these methods sit in inner loops); other input is converted and also checked finite."""
    import functools
    import inspect

    params = inspect.signature(method).parameters
    names = list(params)[1:]
    slots = [(i, name) for i, name in enumerate(names) if name in _VECTORS]
    optional = {name for name in names if params[name].default is None}  # center_of_mass(q, v=None)

    @functools.wraps(method)
    def checked(self, *args, **kwargs):
        nq = self.model.nq
        for i, name in slots:
            if i < len(args):
                x = args[i]
                if not (type(x) is np.ndarray and x.shape == (nq,) and x.dtype == np.float64):
                    args = args[:i] + (self._vector(name, x, name in optional),) + args[i + 1 :]
            elif name in kwargs:
                kwargs[name] = self._vector(name, kwargs[name], name in optional)
        return method(self, *args, **kwargs)

    return checked


def bundled_robots() -> list[str]:
    """Names of the robots pinbiped loads by name: its ``urdf/`` folder (a spec each; real robots'
    specs point into example-robot-data)."""
    folder = resources.files("pinbiped.urdf")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def _resolve(robot: str) -> tuple[Path | None, Path]:
    """(urdf path or None when the spec names it, spec path) for a bundled name or a URDF path."""
    path = Path(robot)
    bundled = robot in bundled_robots() and "/" not in robot and os.sep not in robot  # a path says ./compass
    if not bundled and (path.suffix == ".urdf" or path.exists()):
        if path.is_dir():
            raise PinbipedError(f"URDF {robot}: is a folder, not a URDF file")
        if not path.exists():
            raise PinbipedError(f"URDF {robot}: not found")
        return path, path.with_suffix(".toml")
    if bundled:
        folder = resources.files("pinbiped.urdf")
        urdf = Path(str(folder / f"{robot}.urdf"))
        return (urdf if urdf.exists() else None), Path(str(folder / f"{robot}.toml"))
    raise PinbipedError(f"unknown robot '{robot}'; bundled robots: {', '.join(bundled_robots())}, or give a .urdf path")


def bundled_urdf(name: str) -> Path:
    """The URDF file a bundled robot loads (its own, or the one its spec names)."""
    urdf, spec_path = _resolve(name)
    return urdf if urdf is not None else _spec_urdf(load_spec(spec_path), spec_path)


def robot_summary(name: str) -> dict:
    """{'dof': pinned degrees of freedom, 'mass': [kg], 'contacts': ...} of a bundled robot, read from
    its spec and its URDF's text alone, no model built (``pinbiped robots`` lists every robot):
    the movable joints the spec's reduction leaves, plus the pinned contact's, and ``total_mass``
    of the links. tests/test_cli.py checks it against the built model of each bundled robot."""
    from xml.etree import ElementTree

    spec = load_spec(_resolve(name)[1])
    try:
        root = ElementTree.fromstring(bundled_urdf(name).read_bytes())
    except ElementTree.ParseError as exc:
        raise PinbipedError(f"robot '{name}': its URDF is not XML ({exc})") from None
    movable = [j for j in root.iter("joint") if j.get("type") in ("revolute", "continuous", "prismatic")]
    masses = [float(m.get("value", 0.0)) for link in root.iter("link") for m in link.findall("inertial/mass")]
    return {"dof": len(movable) - len(spec.reduction) + 1, "mass": total_mass(masses), "contacts": list(spec.contacts)}


def total_mass(masses) -> float:
    """The robot's mass [kg] from its links' masses: their correctly rounded sum (independent of the
    order, so of where the robot is pinned)."""
    return math.fsum(masses)


def walk_robot(robot: str, urdf: str, walk_file: str | Path) -> str:
    """What to load for a saved walk: the bundled name when it recorded that robot's own URDF, else
    the recorded URDF path, a relative one read against the walk file's folder (then the current one)."""
    if not urdf:
        return robot
    path = Path(urdf)
    if robot in bundled_robots():
        try:
            if bundled_urdf(robot).resolve() == (path if path.is_absolute() else Path(walk_file).parent / path).resolve():
                return robot
        except PinbipedError:
            pass
    folder = Path(walk_file).resolve().parent
    tries = [path] if path.is_absolute() else [folder / path, Path.cwd() / path]
    tries.append(folder / path.name)  # the walk moved together with its URDF
    for p in tries:
        if p.exists():
            return str(p)
    raise PinbipedError(
        f"URDF {urdf} recorded in {walk_file} not found (looked in {', '.join(str(t.parent) for t in tries)}); give --robot"
    )


def _spec_urdf(spec: RobotSpec, spec_path: Path) -> Path:
    """The URDF a spec names (``urdf = ...``)."""
    if spec.urdf is None:
        raise PinbipedError(f"spec {spec_path} names no URDF and none stands beside it")
    if spec.urdf.startswith("example-robot-data:"):
        rel = spec.urdf.split(":", 1)[1]
        try:
            import example_robot_data

            path = Path(example_robot_data.getModelPath(rel)) / rel
        except Exception as exc:  # not installed, or the path is unknown to it
            raise PinbipedError(f"example-robot-data has no '{rel}' ({exc})".splitlines()[0]) from None
    else:
        path = spec_path.parent / spec.urdf
    if not path.exists():
        raise PinbipedError(f"URDF {path}: not found")
    return path


def reduce_planar(urdf, reduction: dict[str, float]):
    """Lock the named joints at the given angles [rad] (a 3D robot reduced to its sagittal plane):
    each becomes a fixed joint with the rotation baked into its origin."""
    import copy

    yourdfpy = import_holding_sigint("yourdfpy")

    if not reduction:
        return urdf
    robot = copy.deepcopy(urdf.robot)
    joints = {j.name: j for j in robot.joints}
    for name, value in reduction.items():
        j = joints.get(name)
        if j is None or j.type == "fixed":
            movable = sorted(n for n, jj in joints.items() if jj.type != "fixed")
            raise PinbipedError(f"spec [reduction]: '{name}' is not a movable joint; movable joints: {movable}")
        axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
        R = pin.AngleAxis(value, axis / np.linalg.norm(axis)).matrix()
        T = np.eye(4)
        T[:3, :3] = R
        j.origin = (np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)) @ T
        j.type, j.axis, j.limit, j.mimic = "fixed", None, None, None
    from .urdf_read import quiet_yourdfpy

    with quiet_yourdfpy():
        return yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)


def _gravity(g: float, slope: float) -> np.ndarray:
    """Gravity for a ground sloping down toward +x by ``slope`` [rad]; the ground stays z = 0."""
    return np.array([g * math.sin(slope), 0.0, -g * math.cos(slope)])


def _check_inertials(urdf) -> None:
    for link in urdf.robot.links:
        inertial = link.inertial
        if inertial is None:
            continue
        mass = inertial.mass
        if mass is None or not math.isfinite(mass) or mass < 0:
            raise PinbipedError(f"link '{link.name}': mass must be a finite non-negative number, got {mass}")
        inertia = np.asarray(inertial.inertia if inertial.inertia is not None else np.zeros((3, 3)), dtype=float)
        if not np.all(np.isfinite(inertia)):
            raise PinbipedError(f"link '{link.name}': inertia has a non-finite entry")
        if np.linalg.eigvalsh((inertia + inertia.T) / 2).min() < -1e-12:
            raise PinbipedError(f"link '{link.name}': inertia matrix is not positive semi-definite")
    total = sum(link.inertial.mass for link in urdf.robot.links if link.inertial is not None)
    if total <= 0:
        raise PinbipedError(f"URDF '{urdf.robot.name}': total mass is {total}; a robot needs mass")


@dataclass(frozen=True)
class ContactModel:
    """Everything pinned at one contact c, and the robot's quantities in that model.

    model: fixed-base model rooted at c (nq = nv, first joint the ankle). ext_model: the same with
    c freed (q_ext = [x_c, z_c, q]). link_P, link_c: link pitches = link_P q + link_c [rad], rows
    in ``Biped.pitch_links`` order. joint_D: joint angles from link pitches (q = D pitches + d).
    view_P, view_c: paper angles = view_P q + view_c. actuated: torque mask (nv,).
    points: planar kinematics of the other contacts and the fall frame. dyn_class: index of the
    dynamically identical pinned model used for batched ABA.

    The Pinocchio work data is private to this class, one per thread, made on first use (``_data``,
    ``_ext_data``); every other module calls the methods below, or takes its own ``new_data()``.
    States are pinned (q [rad], v [rad/s]) unless a method says "view"; batched methods take
    columns (one robot or sample per column).
    """

    name: str
    index: int
    model: pin.Model
    ext_model: pin.Model
    link_P: np.ndarray
    link_c: np.ndarray
    joint_D: np.ndarray
    view_P: np.ndarray
    view_c: np.ndarray
    actuated: np.ndarray
    others: tuple[int, ...]
    points: PlanarPoints
    ext_frame: dict[str, int]
    dyn_class: int = 0
    _work: threading.local = field(default_factory=threading.local, init=False, repr=False, compare=False)
    _view_inverse: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)
    _view_pitches: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        square = self.view_P.shape[0] == self.view_P.shape[1]
        inverse = np.linalg.inv(self.view_P) if square else None  # computed once
        object.__setattr__(self, "_view_inverse", inverse)
        object.__setattr__(self, "_view_pitches", None if inverse is None else self.points.P @ inverse)  # dψ/dθ

    def __getstate__(self):
        state = dict(self.__dict__)
        del state["_work"]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        object.__setattr__(self, "_work", threading.local())

    # ------------------------------------------------------------------ work data
    def new_data(self) -> pin.Data:
        """A fresh ``pin.Data`` of the pinned model, for a caller's own loop."""
        return self.model.createData()

    def new_ext_data(self) -> pin.Data:
        """A fresh ``pin.Data`` of the extended (contact freed) model."""
        return self.ext_model.createData()

    @property
    def _data(self) -> pin.Data:
        """This thread's work data of the pinned model (each method call may overwrite it)."""
        d = getattr(self._work, "data", None)
        if d is None:
            d = self._work.data = self.model.createData()
        return d

    @property
    def _ext_data(self) -> pin.Data:
        """This thread's work data of the extended model."""
        d = getattr(self._work, "ext_data", None)
        if d is None:
            d = self._work.ext_data = self.ext_model.createData()
        return d

    # ------------------------------------------------------------------ coordinates
    def _inverse(self) -> np.ndarray:
        if self._view_inverse is None:
            n = self.view_P.shape[0]
            raise PinbipedError(f"the view at '{self.name}' has {n} angles for {self.model.nq} joints; it is not invertible")
        return self._view_inverse

    def to_view(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Paper coordinates [angles, rates] of pinned states (q, v of shape (nq,) or (nq, B))."""
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        c = self.view_c if q.ndim == 1 else self.view_c[:, None]
        return np.concatenate([self.view_P @ q + c, self.view_P @ v])

    def from_view(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pinned (q, v) of paper-coordinate states x = [angles, rates], shape (2n,) or (2n, B)."""
        x = np.asarray(x, dtype=float)
        Pinv, n = self._inverse(), self.view_P.shape[0]
        c = self.view_c if x.ndim == 1 else self.view_c[:, None]
        return Pinv @ (x[:n] - c), Pinv @ x[n:]

    def view_affine(self, inverse: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """The view map as a matrix and an offset, for vectorised code: θ = P q + c, or with
        ``inverse`` q = P⁻¹ θ + d (P⁻¹ computed once, when the model was built). Copies."""
        if inverse:
            Pinv = self._inverse()
            return Pinv.copy(), -Pinv @ self.view_c
        return self.view_P.copy(), self.view_c.copy()

    def joint_torque(self, u: np.ndarray) -> np.ndarray:
        """Joint torques [N m] of generalised forces u on the view angles (same power: τ·v = u·θ̇);
        columns of u map column by column. Also the joint-space gradient of a linear view quantity a·θ."""
        return self.view_P.T @ np.asarray(u, dtype=float)

    def view_force(self, tau: np.ndarray) -> np.ndarray:
        """Generalised forces on the view angles of joint torques (the inverse of ``joint_torque``)."""
        return self._inverse().T @ np.asarray(tau, dtype=float)

    def view_gain(self, k: np.ndarray) -> np.ndarray:
        """Joint-space matrix Pᵀ diag(k) P of a diagonal gain k on the view angles (stiffness [N m/rad]
        or damping [N m s/rad]): τ = -K q for u = -k θ."""
        k = np.broadcast_to(np.asarray(k, dtype=float), (self.view_P.shape[0],))
        return self.view_P.T @ (k[:, None] * self.view_P)

    def _vector(self, name: str, x, optional: bool = False):
        """A joint vector of this model: (nq,) finite floats (None where ``optional``), or PinbipedError naming it."""
        if x is None and optional:
            return None
        try:
            a = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            raise PinbipedError(f"{name} must be {self.model.nq} numbers (the pinned joints), got {type(x).__name__}") from None
        if a.shape != (self.model.nq,):
            raise PinbipedError(f"{name} must be {self.model.nq} numbers (the joints pinned at {self.name}), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise PinbipedError(f"{name} has a non-finite entry: {a.tolist()}")
        return a

    # ------------------------------------------------------------------ dynamics (Pinocchio)
    @_joint_vectors
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix (CRBA), symmetric [kg m^2]."""
        return symmetrize(pin.crba(self.model, self._data, q))

    @_joint_vectors
    def inverse_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q)⁻¹, symmetric [1/(kg m^2)]."""
        return symmetrize(pin.computeMinverse(self.model, self._data, q))

    @_joint_vectors
    def view_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """The inertia matrix in the view angles, P⁻ᵀ M P⁻¹ [kg m^2]."""
        Pinv = self._inverse()
        return Pinv.T @ self.mass_matrix(q) @ Pinv

    @_joint_vectors
    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations [rad/s^2] (ABA)."""
        return np.array(pin.aba(self.model, self._data, q, v, tau))

    @_joint_vectors
    def acceleration_derivatives(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(∂a/∂q, ∂a/∂v, M⁻¹) of the joint accelerations (Pinocchio's ABA derivatives)."""
        d = self._data
        pin.computeABADerivatives(self.model, d, q, v, tau)
        return np.array(d.ddq_dq), np.array(d.ddq_dv), symmetrize(d.Minv)

    @_joint_vectors
    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Joint torques [N m] that give accelerations a [rad/s^2] at (q, v) (RNEA)."""
        return np.array(pin.rnea(self.model, self._data, q, v, a))

    @_joint_vectors
    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Joint torques that hold posture q at rest against gravity [N m]."""
        return np.array(pin.computeGeneralizedGravity(self.model, self._data, q))

    @_joint_vectors
    def gravity_stiffness(self, q: np.ndarray) -> np.ndarray:
        """∂(gravity torque)/∂q = ∂²U/∂q² [N m/rad]."""
        return np.array(pin.computeGeneralizedGravityDerivatives(self.model, self._data, q))

    @_joint_vectors
    def view_gravity_stiffness(self, q: np.ndarray) -> np.ndarray:
        """∂²U/∂θ² in the view angles, P⁻ᵀ (∂g/∂q) P⁻¹ [N m/rad] (negative diagonal: gravity tips that angle over)."""
        Pinv = self._inverse()
        return Pinv.T @ self.gravity_stiffness(q) @ Pinv

    @_joint_vectors
    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic energy [J]."""
        return float(pin.computeKineticEnergy(self.model, self._data, q, v))

    @_joint_vectors
    def potential_energy(self, q: np.ndarray) -> float:
        """Potential energy in the (slope-rotated) gravity field, zero at the stance contact [J]."""
        return float(pin.computePotentialEnergy(self.model, self._data, q))

    @_joint_vectors
    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic plus potential energy [J]."""
        return self.kinetic_energy(q, v) + self.potential_energy(q)

    @_joint_vectors
    def center_of_mass(self, q: np.ndarray, v: np.ndarray | None = None):
        """Centre of mass relative to the stance contact, world axes [m]; with v also its velocity
        [m/s]: (com, vcom)."""
        if v is None:
            return np.array(pin.centerOfMass(self.model, self._data, q))
        pin.centerOfMass(self.model, self._data, q, v)
        return np.array(self._data.com[0]), np.array(self._data.vcom[0])

    @_joint_vectors
    def ground_reaction(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Force of the ground on the robot at the stance contact, world (x, z) [N]: m (a_com - g)."""
        d = self._data
        a = pin.aba(self.model, d, q, v, tau)
        pin.centerOfMass(self.model, d, q, v, a)
        f = d.mass[0] * (d.acom[0] - self.model.gravity.linear)
        return np.array([f[0], f[2]])

    # ------------------------------------------------------------------ frames
    @_joint_vectors
    def frame_position(self, frame: str, q: np.ndarray) -> np.ndarray:
        """World position of a frame (a link name) relative to the stance contact [m]."""
        d = self._data
        pin.framesForwardKinematics(self.model, d, q)
        return np.array(d.oMf[self._frame(frame)].translation)

    @_joint_vectors
    def link_placements(self, links, q: np.ndarray) -> dict[str, np.ndarray]:
        """4x4 pose of each named link frame relative to the stance contact, world axes [m], at q."""
        d = self._data
        pin.framesForwardKinematics(self.model, d, q)
        return {name: d.oMf[self.model.getFrameId(name, pin.BODY)].homogeneous for name in links}

    @_joint_vectors
    def frame_height(self, frame: str, q: np.ndarray) -> float:
        """Height of a frame above the stance contact (world z) [m]."""
        return float(self.frame_position(frame, q)[2])

    @_joint_vectors
    def frame_height_jacobian(self, frame: str, q: np.ndarray) -> np.ndarray:
        """∂(frame height)/∂q [m/rad]."""
        d = self._data
        pin.computeJointJacobians(self.model, d, q)
        pin.updateFramePlacements(self.model, d)
        return np.array(pin.getFrameJacobian(self.model, d, self._frame(frame), pin.LOCAL_WORLD_ALIGNED)[2])

    @_joint_vectors
    def view_frame_height_gradient(self, frame: str, q: np.ndarray) -> np.ndarray:
        """∂(frame height)/∂θ in the view angles [m/rad]."""
        return self.frame_height_jacobian(frame, q) @ self._inverse()

    # ------------------------------------------------------------------ extended model (contact freed)
    @_joint_vectors
    def ext_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix of the extended model, coordinates [x_c, z_c, q], at pinned posture q with
        the stance contact at the origin (CRBA, symmetric) [kg, kg m, kg m^2]."""
        return symmetrize(pin.crba(self.ext_model, self._ext_data, np.concatenate([[0.0, 0.0], q])))

    @_joint_vectors
    def ext_contact_jacobian(self, frame: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(J, p) of a contact frame in the extended model at pinned posture q (stance contact at the
        origin): J the world (x, z) rows of its Jacobian [m/rad, 1 for x_c, z_c], p its world (x, z) [m]."""
        d, fid = self._ext_data, self.ext_frame[frame]
        pin.computeJointJacobians(self.ext_model, d, np.concatenate([[0.0, 0.0], q]))
        pin.updateFramePlacements(self.ext_model, d)
        p = d.oMf[fid].translation
        return pin.getFrameJacobian(self.ext_model, d, fid, pin.LOCAL_WORLD_ALIGNED)[[0, 2], :], np.array([p[0], p[2]])

    def point_heights(self, Q: np.ndarray) -> np.ndarray:
        """Heights [m] of the other contacts (then the fall frame) for configurations Q (nq, B): rows."""
        return self.points.positions(np.asarray(Q, dtype=float))[1]

    def point_vertical_velocities(self, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """Vertical velocities [m/s] of the other contacts (then the fall frame) for states (Q, V), each (nq, B): rows."""
        return self.points.velocities(np.asarray(Q, dtype=float), np.asarray(V, dtype=float))[1]

    def point_height_gradients(self, Q: np.ndarray, view: bool = False, rows: int | None = None) -> np.ndarray:
        """∂(height)/∂q of the other contacts (then the fall frame), shape (points, B, nq) for Q (nq, B);
        ``view``: with respect to the view angles instead; ``rows``: the first ``rows`` points only."""
        pts = self.points
        psi = pts.P @ np.asarray(Q, dtype=float) + pts.c[:, None]  # joint pitches (njoints, B)
        sin, cos = np.sin(psi).T, np.cos(psi).T  # (B, njoints)
        to = pts.P  # dψ/dq
        if view:
            self._inverse()  # a PinbipedError for a view that is not invertible
            to = self._view_pitches  # dψ/dθ
        # z = B cos ψ - A sin ψ per point row; dz/dψ = -B sin ψ - A cos ψ
        return np.array([-(sin * b + cos * a) @ to for a, b in zip(pts.A[:rows], pts.B[:rows])])

    def _frame(self, name: str) -> int:
        if not isinstance(name, str):
            raise PinbipedError(f"frame must be a frame's name (str), got {type(name).__name__}")
        if not self.model.existFrame(name):
            raise PinbipedError(f"frame '{name}' does not exist in the model pinned at '{self.name}'")
        return self.model.getFrameId(name)


@cache
def lower_indices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the strict lower triangle of an n x n matrix (Pinocchio fills the upper one)."""
    return np.tril_indices(n, -1)


def symmetrize(M) -> np.ndarray:
    """A copy of Pinocchio's upper-triangular M (or M⁻¹) made symmetric."""
    M = np.array(M)
    lower = lower_indices(M.shape[0])
    M[lower] = M.T[lower]
    return M


NO_EFFORT_LIMIT = 1e9  # [N m] an URDF effort limit at or above this means none


@dataclass(frozen=True)
class Biped:
    """A planar biped (or rimless wheel) ready to simulate; build it with ``Biped.from_urdf``.

    contacts: one ContactModel per contact frame. slope [rad], gravity [m/s^2] magnitude.
    links: URDF link names; pitch_links: those turning about y only (the rows of the pitch maps).
    pools: one ``pinocchio.ModelPool`` per dynamics
    class. mass: total mass [kg]. notes: what tolerant reading changed (``urdf_read``).
    urdf_sha256: hash of the URDF file's text (saved walks carry it). joint_limits: URDF position
    limits (lower, upper) [rad] of the movable joints that have finite ones. spec_path: absolute path
    of the spec file loaded ('' when a ``RobotSpec`` was given; saved walks carry it). efforts: the
    joints' effort limits at the joint [N m], of those that have one (``Reading.efforts``; a bound of
    1e9 or more means none).
    """

    name: str
    spec: RobotSpec
    urdf_path: str
    contacts: tuple[ContactModel, ...]
    links: tuple[str, ...]
    pitch_links: tuple[str, ...]
    slope: float
    gravity: float
    pools: tuple = field(repr=False, default=())
    mass: float = 0.0
    notes: tuple[str, ...] = ()
    urdf_sha256: str = ""
    joint_limits: dict[str, tuple[float, float]] = field(default_factory=dict)
    locks: JointLocks | None = field(repr=False, default=None)
    spec_path: str = ""
    efforts: dict[str, float] = field(default_factory=dict)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        robot: str | Path,
        spec: str | Path | RobotSpec | None = None,
        slope: float | None = None,
        gravity: float | None = None,
    ) -> Biped:
        """Load a bundled robot by name, or a URDF path with its spec (default: same stem, .toml).
        ``slope`` [rad] in (-pi/2, pi/2) and ``gravity`` [m/s^2] >= 0 replace the spec's."""
        from . import validate

        if not isinstance(robot, (str, Path)) or not str(robot):
            raise PinbipedError(f"robot must be a bundled robot's name or a .urdf path, got {robot!r}"[:200])
        if spec is not None and not isinstance(spec, (str, Path, RobotSpec)):
            raise PinbipedError(f"spec must be a .toml path or a RobotSpec, got {type(spec).__name__}")
        if slope is not None:
            slope = validate.number("slope [rad]", slope, -math.pi / 2, math.pi / 2, lo_open=True, hi_open=True)
        if gravity is not None:
            gravity = validate.number("gravity [m/s^2] (a magnitude)", gravity, 0.0)
        urdf_path, spec_path = _resolve(str(robot))
        loaded = ""  # the spec file read, if any
        if spec is None:
            spec = load_spec(spec_path)
            loaded = str(Path(spec_path).resolve())
        elif not isinstance(spec, RobotSpec):
            spec_path = Path(spec)
            spec = load_spec(spec)
            loaded = str(spec_path.resolve())
        if urdf_path is None or (spec.urdf is not None and not Path(str(robot)).suffix == ".urdf"):
            urdf_path = _spec_urdf(spec, Path(spec_path))
        reading = read_urdf(str(urdf_path))
        _check_inertials(reading.urdf)
        gravity = spec.gravity if gravity is None else gravity  # 0.0 is zero gravity, not "the spec's"
        b = cls._build(reading.urdf, spec, str(urdf_path), spec.slope if slope is None else slope, gravity)
        efforts = {n: float(e) for n, e in reading.efforts.items() if e is not None and 0 < e < NO_EFFORT_LIMIT}
        return replace(b, notes=reading.notes, urdf_sha256=reading.text_sha256, spec_path=loaded, efforts=efforts)

    def at_slope(self, slope: float) -> Biped:
        """The same robot on another slope [rad] in (-pi/2, pi/2): its pinned models copied with
        the new gravity direction, nothing read again (~0.2 ms against ~27 ms for ``from_urdf``;
        a continuation over the slope builds a robot per corrector step)."""
        slope = validate.number("slope [rad]", slope, -math.pi / 2, math.pi / 2, lo_open=True, hi_open=True)
        g = pin.Motion(_gravity(self.gravity, slope), np.zeros(3))
        contacts = []
        for cm in self.contacts:
            model, ext = pin.Model(cm.model), pin.Model(cm.ext_model)
            model.gravity, ext.gravity = g, g
            contacts.append(replace(cm, model=model, ext_model=ext))
        pools, seen = [], set()
        for cm in contacts:
            if cm.dyn_class not in seen:
                seen.add(cm.dyn_class)
                pools.append(pin.ModelPool(cm.model, 1))
        locks = self.locks
        if locks is not None:
            locks = JointLocks(
                tuple(contacts), locks.names, locks.stops, locks.direction, locks.q_index, locks.sign, locks.legs, locks.kinds
            )
        return replace(self, contacts=tuple(contacts), slope=slope, pools=tuple(pools), locks=locks)

    def load_urdf(self):
        """The robot's URDF as used here (planar reduction applied), parsed by yourdfpy."""
        return reduce_planar(load_urdf(self.urdf_path), self.spec.reduction)

    @classmethod
    def _build(cls, urdf, spec: RobotSpec, urdf_path: str, slope: float, g: float) -> Biped:
        if not math.isfinite(slope):
            raise PinbipedError(f"slope must be a finite number of radians, got {slope}")
        urdf = reduce_planar(urdf, spec.reduction)
        link_names = tuple(link.name for link in urdf.robot.links)
        pitch_links = _planar_links(urdf, urdf_path)
        joints = {j.name: j for j in urdf.robot.joints}
        for c in spec.contacts:
            if c not in link_names:
                raise PinbipedError(f"contact frame '{c}' is not a link of {urdf_path}; links: {', '.join(link_names)}")
        for a in spec.actuated:
            if a not in joints or joints[a].type == "fixed":
                movable = [n for n, j in joints.items() if j.type != "fixed"]
                raise PinbipedError(f"actuated joint '{a}' is not a movable joint of {urdf_path}; joints: {movable}")
        if spec.guard.fall_frame is not None and spec.guard.fall_frame not in link_names:
            raise PinbipedError(f"guard.fall_frame '{spec.guard.fall_frame}' is not a link; links: {', '.join(link_names)}")
        gvec = _gravity(g, slope)
        contacts = []
        for index, cname in enumerate(spec.contacts):
            contacts.append(cls._contact_model(urdf, spec, urdf_path, cname, index, link_names, pitch_links, gvec))
        contacts = _dynamics_classes(contacts)
        nq = contacts[0].model.nq
        if spec.view_names and len(spec.view_names) > nq:
            raise PinbipedError(
                f"{urdf_path}: the spec's [view] names {len(spec.view_names)} angles but the model has {nq} joints "
                "after [reduction] (a joint locked since [view] was written?): one angle per joint; delete [view] "
                "and [initial] x0, or write the spec anew (pinbiped init --force)"
            )
        n_view = len(spec.view_names) or nq
        if spec.x0 is not None and len(spec.x0) != 2 * n_view:
            raise PinbipedError(
                f"{urdf_path}: the spec's [initial] x0 has {len(spec.x0)} numbers; the robot's state has {2 * n_view} "
                f"(its {n_view} angles, then their rates): fix x0 or delete it (the start is then the zero state)"
            )
        pools = []
        for cm in contacts:
            if cm.dyn_class == len(pools):
                pools.append(pin.ModelPool(cm.model, 1))
        mass = total_mass(link.inertial.mass for link in urdf.robot.links if link.inertial is not None)
        limits = {
            j.name: (float(j.limit.lower), float(j.limit.upper))
            for j in urdf.robot.joints
            if j.type == "revolute" and j.limit is not None and j.limit.lower is not None and j.limit.upper is not None
        }
        locks = joint_locks(urdf, spec, contacts, urdf_path)
        fields = (spec.name, spec, urdf_path, tuple(contacts), link_names, pitch_links, slope, g, tuple(pools), mass)
        return cls(*fields, joint_limits=limits, locks=locks)

    @staticmethod
    def _contact_model(urdf, spec, urdf_path, cname, index, link_names, pitch_links, gvec) -> ContactModel:
        xml, shift = reroot(urdf, cname)
        where = f"{urdf_path} pinned at '{cname}'"
        model = build_model(xml, where, pin.JointModelRY())
        root = pin.JointModelComposite(pin.JointModelPX())
        root.addJoint(pin.JointModelPZ())
        root.addJoint(pin.JointModelRY())
        ext = build_model(xml, where, root)
        for m in (model, ext):
            for lname, F in shift.items():  # put the original link frames back
                fid = m.getFrameId(lname, pin.BODY)
                frame = m.frames[fid]
                frame.placement = frame.placement * pin.SE3(F).inverse()
                m.frames[fid] = frame
            m.gravity = pin.Motion(gvec, np.zeros(3))
        check_planar(model, where, list(spec.contacts))
        if model.nq != model.nv:
            raise PinbipedError(f"{where}: nq != nv; only revolute joints are supported")
        data = model.createData()
        frame_id = {}
        for name in link_names:
            frame_id[name] = model.getFrameId(name, pin.BODY)

        def fid(name: str) -> int:
            if name in frame_id:
                return frame_id[name]
            if model.existFrame(name):
                return model.getFrameId(name)
            raise PinbipedError(f"{where}: frame '{name}' does not exist")

        def link_pitches(q):
            pin.framesForwardKinematics(model, data, q)
            return [pitch(data.oMf[frame_id[n]].rotation) for n in pitch_links]

        link_P, link_c = fit_affine_angles(model, link_pitches, where)
        # joint angle = pitch(child link) - pitch(parent link) - offset; the ankle's parent is the ground
        D = np.zeros((model.nq, len(pitch_links)))
        link_of_joint = {}
        for k, name in enumerate(pitch_links):
            link_of_joint.setdefault(model.frames[frame_id[name]].parentJoint, k)
        for j in range(1, model.njoints):
            D[model.idx_qs[j], link_of_joint[j]] += 1.0
            if model.parents[j] > 0:
                D[model.idx_qs[j], link_of_joint[model.parents[j]]] -= 1.0

        segments = _view_segments(spec, cname, model)

        def view_angles(q):
            pin.framesForwardKinematics(model, data, q)
            out = []
            for a, b in segments:
                d = data.oMf[fid(b)].translation - data.oMf[fid(a)].translation
                if math.hypot(d[0], d[2]) < 1e-9:  # no direction: atan2 would give an arbitrary angle
                    raise PinbipedError(
                        f"{where}: [view] segment from '{a}' to '{b}' has no length (the frames coincide, "
                        f"{math.hypot(d[0], d[2]):.2g} m apart in the x-z plane), so its angle is undefined; "
                        "a segment needs two frames apart (a zero-length leg?)"
                    )
                out.append(math.atan2(d[0], d[2]))
            return out

        if segments:
            view_P, view_c = fit_affine_angles(model, view_angles, f"{where} view")
            if view_P.shape[0] == view_P.shape[1] and np.linalg.matrix_rank(view_P) < view_P.shape[0]:
                raise PinbipedError(
                    f"{where}: the [view] segments {[list(sg) for sg in segments]} do not give independent angles "
                    f"(their map from the joint angles is singular: {view_P.astype(int).tolist()}); pick segments along different links"
                )
        else:
            view_P, view_c = np.eye(model.nq), np.zeros(model.nq)
        actuated = np.zeros(model.nv)
        for j in range(1, model.njoints):
            name = model.names[j]
            if (name == ANKLE and spec.ankle_actuated) or name in spec.actuated:
                actuated[model.idx_vs[j]] = 1.0
        others = tuple(i for i, c in enumerate(spec.contacts) if c != cname)
        point_frames = [frame_id[spec.contacts[i]] for i in others]
        if spec.guard.fall_frame is not None:
            point_frames.append(frame_id[spec.guard.fall_frame])
        points = PlanarPoints(model, point_frames, where)
        ext_frame = {name: ext.getFrameId(name, pin.BODY) for name in link_names}
        return ContactModel(
            cname,
            index,
            model,
            ext,
            link_P,
            link_c,
            D,
            view_P,
            view_c,
            actuated,
            others,
            points,
            ext_frame,
        )

    # ------------------------------------------------------------------ coordinates
    @validate.checked(name=validate.text)
    def contact_index(self, name: str) -> int:
        """Index of a contact frame by name."""
        for cm in self.contacts:
            if cm.name == name:
                return cm.index
        raise PinbipedError(f"'{name}' is not a contact of {self.name}; contacts: {list(self.spec.contacts)}")

    @property
    def nq(self) -> int:
        """Joint coordinates of a pinned model (the ankle first)."""
        return self.contacts[0].model.nq

    @validate.checked(c_from=validate.contact_of, c_to=validate.contact_of, q=validate.joint_vector, v=validate.joint_vector)
    def relabel(self, c_from: int, c_to: int, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of the model pinned at ``c_from`` expressed in the model pinned at ``c_to``."""
        a, b = self.contacts[c_from], self.contacts[c_to]
        pitches = a.link_P @ q + a.link_c
        q_new = wrap(b.joint_D @ (pitches - b.link_c))
        return q_new, b.joint_D @ (a.link_P @ v)

    def to_view(self, contact: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Paper coordinates [angles, rates] of a pinned state (works on columns too)."""
        from . import validate

        cm = self.contacts[validate.contact(self, contact)]
        q, v = _floats("q", q), _floats("v", v)
        if q.shape != v.shape or q.ndim not in (1, 2) or q.shape[0] != self.nq:
            raise PinbipedError(f"q and v must each be {self.nq} numbers (or {self.nq} rows), got shapes {q.shape} and {v.shape}")
        return cm.to_view(q, v)

    def from_view(self, contact: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pinned (q, v) from paper coordinates [angles, rates] (checked: one state, finite)."""
        if type(contact) is not int or not 0 <= contact < len(self.contacts):  # the usual int passes at once
            from . import validate

            contact = validate.contact(self, contact)
        cm = self.contacts[contact]
        n = cm.view_P.shape[0]
        x = _floats("state", x)
        if x.shape != (2 * n,):
            names = list(self.spec.view_names) or [f"q{i}" for i in range(n)]
            raise PinbipedError(f"state of {self.name} needs {2 * n} numbers ({names} and their rates), got {x.size}")
        if not np.all(np.isfinite(x)):
            raise PinbipedError(f"state has a non-finite entry: {x.tolist()}")
        if n != self.nq:
            raise PinbipedError(f"the view of {self.name} has {n} angles for {self.nq} joints; it is not invertible")
        return cm.from_view(x)

    def view_relabel(self, c_from: int, c_to: int) -> tuple[np.ndarray, np.ndarray]:
        """The relabelling in view angles, θ' = C θ + offset, from the model pinned at ``c_from`` to
        the one at ``c_to`` (``relabel`` without its wrap to (-π, π]); rates map by C."""
        from . import validate

        a, b = self.contacts[validate.contact(self, c_from, "c_from")], self.contacts[validate.contact(self, c_to, "c_to")]
        Pinv = a._inverse()
        C = b.view_P @ b.joint_D @ a.link_P @ Pinv
        offset = b.view_P @ b.joint_D @ (a.link_P @ (-Pinv @ a.view_c) + a.link_c - b.link_c) + b.view_c
        return C, offset

    @property
    def view_names(self) -> list[str]:
        """Names of the paper coordinates (angles), then their rates."""
        names = list(self.spec.view_names) or [f"q{i}" for i in range(self.nq)]
        return names + [f"d{n}" for n in names]

    def default_state(self) -> tuple[int, np.ndarray]:
        """(contact index, paper-coordinate state) from the spec's [initial] table."""
        c = self.contact_index(self.spec.initial_contact or self.spec.contacts[0])
        if self.spec.x0 is None:
            return c, np.zeros(2 * self.nq)
        return c, np.asarray(self.spec.x0, dtype=float)

    def describe(self) -> dict:
        """A summary for people and for ``--json``."""
        cm = self.contacts[0]
        return {
            "name": self.name,
            "urdf": self.urdf_path,
            "dof_pinned": cm.model.nq,
            "mass": self.mass,
            "contacts": list(self.spec.contacts),
            "actuated": [cm.model.names[j] for j in range(1, cm.model.njoints) if cm.actuated[cm.model.idx_vs[j]]],
            "view": self.view_names,
            "dynamics_classes": len(self.pools),
            "slope": self.slope,
            "joint_limits": {n: list(v) for n, v in self.joint_limits.items()},
        }


def _planar_links(urdf, urdf_path) -> tuple[str, ...]:
    """Links whose frames turn about y only relative to their body (sensor frames and other fixed
    decorations of a 3D robot may be turned any way: they are left out of the pitch maps)."""
    with_y = []
    model = build_model(urdf_xml(urdf), str(urdf_path))
    for link in urdf.robot.links:
        f = model.frames[model.getFrameId(link.name, pin.BODY)]
        if is_y_rotation(f.placement.rotation):
            with_y.append(link.name)
    return tuple(with_y)


def _view_segments(spec: RobotSpec, cname: str, model: pin.Model) -> tuple[tuple[str, str], ...]:
    if cname in spec.view_segments:
        return spec.view_segments[cname]
    twin = spec.mirrored(cname)
    if twin in spec.view_segments:
        return tuple((spec.mirrored(a), spec.mirrored(b)) for a, b in spec.view_segments[twin])
    if spec.view_names:
        raise PinbipedError(f"spec [view] gives no segments for contact '{cname}' (nor for its mirror)")
    return ()


def _dynamics_classes(contacts: list[ContactModel]) -> list[ContactModel]:
    """Group pinned models that are dynamically identical (same M(q), gravity, actuation)."""
    rng = np.random.default_rng(1)
    reps: list[ContactModel] = []
    out = []
    for cm in contacts:
        cls = None
        for k, rep in enumerate(reps):
            if rep.model.nq != cm.model.nq or not np.array_equal(rep.actuated, cm.actuated):
                continue
            same = True
            for _ in range(3):
                q = rng.uniform(-1, 1, cm.model.nq)
                v = rng.uniform(-1, 1, cm.model.nv)
                t = rng.uniform(-1, 1, cm.model.nv)
                a1 = pin.aba(rep.model, rep._data, q, v, t)
                a2 = pin.aba(cm.model, cm._data, q, v, t)
                if not np.allclose(a1, a2, rtol=1e-12, atol=1e-12):
                    same = False
                    break
            if same:
                cls = k
                break
        if cls is None:
            cls = len(reps)
            reps.append(cm)
        out.append(replace(cm, dyn_class=cls))
    return out
