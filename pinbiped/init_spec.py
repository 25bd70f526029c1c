"""``pinbiped init URDF``: a starter spec guessed from the URDF, for the user to edit.

Contacts: leaf links named like feet (foot, toe, sole, ankle), else every leaf link. Mirror pairs:
names that differ only by a left/right token (left/right, l/r, FL/FR, L/R). Joints whose axis is
not the sagittal-plane normal y go to [reduction] (locked at 0). All other movable joints are
listed as actuated.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import tomli_w

from .errors import PinbipedError
from .reroot import check_tree, load_urdf

FOOT_WORDS = ("foot", "toe", "sole", "ankle")
SIDES = [
    ("left", "right"),
    ("Left", "Right"),
    ("LEFT", "RIGHT"),
    ("FL", "FR"),
    ("HL", "HR"),
    ("l_", "r_"),
    ("L_", "R_"),
    ("_l", "_r"),
    ("_L", "_R"),
]


def _mirror(name: str, names: set[str]) -> str | None:
    for a, b in SIDES:
        for x, y in ((a, b), (b, a)):
            if x in name:
                other = name.replace(x, y, 1)
                if other in names and other != name:
                    return other
    return None


def guess_spec(urdf_path: str | Path) -> dict:
    """The starter spec as a dict (what ``init`` writes)."""
    urdf = load_urdf(str(urdf_path))
    root = check_tree(urdf.robot)
    links = [link.name for link in urdf.robot.links]
    parents = {j.parent for j in urdf.robot.joints}
    leaves = [n for n in links if n not in parents]
    feet = [n for n in leaves if any(w in n.lower() for w in FOOT_WORDS)] or leaves
    movable = [j for j in urdf.robot.joints if j.type != "fixed"]
    reduction, actuated = {}, []
    for j in movable:
        axis = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
        axis = axis / np.linalg.norm(axis)
        if abs(abs(axis[1]) - 1.0) > 1e-9 or j.type not in ("revolute", "continuous"):
            reduction[j.name] = 0.0
        else:
            actuated.append(j.name)
    name_set = set(links) | {j.name for j in urdf.robot.joints}
    mirror, seen = [], set()
    for n in sorted(name_set):
        m = _mirror(n, name_set)
        if m and n not in seen and m not in seen:
            mirror.append([n, m])
            seen |= {n, m}
    try:
        model = pin.buildModelFromXML(Path(urdf_path).read_text())
    except Exception as exc:
        raise PinbipedError(f"{urdf_path}: Pinocchio could not load it ({exc})".splitlines()[0]) from None
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    height = {f.name: data.oMf[i].translation[2] for i, f in enumerate(model.frames)}
    low = min(height.get(c, 0.0) for c in feet)
    root_height = height.get(root, 0.0) - low
    spec = {
        "name": re.sub(r"\W+", "_", urdf.robot.name or Path(urdf_path).stem),
        "description": f"starter spec written by pinbiped init from {Path(urdf_path).name}: edit me",
        "contacts": feet,
        "actuated": actuated,
        "ankle_actuated": False,
        "mirror": mirror,
        "gravity": 9.81,
        "guard": {
            "min_step_time": 0.1,
            "min_step_length": 0.05,
            "max_step_time": 3.0,
            "fall_frame": root,
            "fall_height": round(0.5 * root_height, 4) if root_height > 0 else 0.0,
        },
        "initial": {"contact": feet[0], "slope": 0.0},
    }
    if reduction:
        spec["reduction"] = reduction
    return spec


def write_spec(urdf_path: str | Path, out: str | Path | None = None, force: bool = False) -> Path:
    """Write the starter spec beside the URDF (same stem, .toml) or to ``out``."""
    out = Path(out) if out else Path(urdf_path).with_suffix(".toml")
    if out.exists() and not force:
        raise PinbipedError(f"{out} exists; use --force to overwrite it")
    spec = guess_spec(urdf_path)
    header = (
        "# Starter spec from `pinbiped init`. Check the contacts (links that touch the ground), the\n"
        "# actuated joints, the mirror pairs and [reduction] (joints locked for the sagittal plane),\n"
        "# then add a [view] of paper coordinates and an initial state x0 if you want them.\n"
    )
    out.write_text(header + tomli_w.dumps(spec))
    return out
