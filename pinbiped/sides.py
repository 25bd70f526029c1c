"""Left/right names: the side tokens robots are written with, and the pairs they give.

``mirror_of("left_knee", names)`` is ``"right_knee"`` when that name exists. Tokens: left/right in
any case, FL/FR and HL/HR (quadruped-style legs of a biped), l_/r_, _l/_r, _a/_b, and a leading
L/R or l/r before a capital or a separator (``LHipPitch``, ``l_sole``).
"""

from __future__ import annotations

SIDES = (
    ("left", "right"),
    ("Left", "Right"),
    ("LEFT", "RIGHT"),
    ("FL", "FR"),
    ("HL", "HR"),
    ("l_", "r_"),
    ("L_", "R_"),
    ("_l", "_r"),
    ("_L", "_R"),
    ("_a", "_b"),
    ("_A", "_B"),
)


def mirror_of(name: str, names: set[str]) -> str | None:
    """The other side's name of ``name`` among ``names``, or None."""
    for a, b in SIDES:
        for x, y in ((a, b), (b, a)):
            if x in name:
                other = name.replace(x, y, 1)
                if other in names and other != name:
                    return other
    for x, y in (("L", "R"), ("R", "L"), ("l", "r"), ("r", "l")):  # LHipPitch / RHipPitch, lleg / rleg
        if name.startswith(x) and len(name) > 1 and (name[1].isupper() or name[1] in "_-"):
            other = y + name[1:]
            if other in names:
                return other
    return None


def mirror_pairs(names: set[str]) -> list[list[str]]:
    """Every [name, other side's name] pair of ``names``, each name in one pair, sorted."""
    out, seen = [], set()
    for n in sorted(names):
        m = mirror_of(n, names)
        if m and n not in seen and m not in seen:
            out.append([n, m])
            seen |= {n, m}
    return out
