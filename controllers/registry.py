"""Controllers by name, for the command line and for sweeps (whose chunks travel to workers as
plain data): ``make(name, biped, params) -> controller or None``."""

from __future__ import annotations

from pinbiped import Biped, PinbipedError

NAMES = ("passive", "vpdw")


def make(name: str, biped: Biped, params: dict | None = None):
    """Build the controller ``name`` for ``biped`` with keyword parameters ``params``."""
    params = dict(params or {})
    if name == "passive":
        if params:
            raise PinbipedError(f"the passive controller takes no parameters, got {sorted(params)}")
        return None
    if name == "vpdw":
        from .vpdw import VPDW, VPDWParams

        try:
            return VPDW(biped, VPDWParams(**params))
        except TypeError as exc:
            raise PinbipedError(f"vpdw: {exc}") from None
    raise PinbipedError(f"unknown controller '{name}'; choose one of {list(NAMES)}")


def make_batch(name: str, biped: Biped, params: list[dict]):
    """One controller for a batch of robots, robot i with ``params[i]`` (None for passive)."""
    if name == "passive":
        return make(name, biped, params[0] if params else None)
    if name == "vpdw":
        from .vpdw import VPDW, VPDWParams

        try:
            return VPDW(biped, [VPDWParams(**p) for p in params])
        except TypeError as exc:
            raise PinbipedError(f"vpdw: {exc}") from None
    raise PinbipedError(f"unknown controller '{name}'; choose one of {list(NAMES)}")
