"""The exception hierarchy shared by every lvstab package.

Each message names what is wrong and what is allowed, in one line, so that the
command line can print it as it is and exit with code 2.
"""


class LvstabError(Exception):
    """Base class of every error lvstab raises on purpose."""


class InputError(LvstabError, ValueError):
    """A case, vehicle, campaign or argument is malformed or out of range."""


class NumericalError(LvstabError, RuntimeError):
    """A solve failed or produced non-finite numbers."""


class StorageError(LvstabError, OSError):
    """A result directory or model directory is missing, damaged or foreign."""


def field_error(field: str, allowed: str, got: object) -> InputError:
    """``InputError`` in the project's one-line form: field, what is allowed, what came."""
    return InputError(f"{field}: expected {allowed}, got {got!r}")
