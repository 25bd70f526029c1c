"""The one exception root of pinbiped."""


class PinbipedError(Exception):
    """Bad input or an impossible request; the message names the bad value and the valid choices."""
