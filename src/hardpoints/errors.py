"""The one family of exceptions that hardpoints raises for bad input.

Every error names what is wrong (file, line, part, mark, load case, joint) and says how
to fix it. The CLI prints ``str(error)`` on one line and exits with a non-zero status.
"""

from __future__ import annotations

__all__ = [
    "HardpointsError",
    "InputError",
    "MeasurementError",
    "MechanismError",
    "IdentificationError",
    "OptionError",
    "OutputError",
]


class HardpointsError(Exception):
    """Base class of every error hardpoints raises on purpose."""


class InputError(HardpointsError, ValueError):
    """A file cannot be read: missing, empty, malformed. The message names file and line."""


class MeasurementError(HardpointsError, ValueError):
    """The measured marks cannot be used as given (too few marks, collinear marks, ...)."""


class MechanismError(HardpointsError, ValueError):
    """The mechanism description is inconsistent (unknown joint type, unknown part, ...)."""


class IdentificationError(HardpointsError, ValueError):
    """A joint cannot be identified from the data it was given."""


class OptionError(IdentificationError):
    """An option of an identification (or of reading its input) out of its range: the message starts
    with the option's name (``noise_mm = -1.0: must be at least 0 mm``). The command line reports it
    as a usage error (status 2) under its own name for the option (``--noise-mm``)."""

    def __init__(self, message: str, option: str = "") -> None:
        super().__init__(message)
        #: The option, as Python names it (``noise_mm``); set by the one that checked it.
        self.option = option

    @property
    def usage(self) -> str:
        """The message without the option's name, for a caller that names the option its own way."""
        message = str(self)
        for prefix in (f"{self.option} = ", f"unknown {self.option} ", f"{self.option} "):
            if self.option and message.startswith(prefix):
                return message[len(prefix) :]
        return message


class OutputError(HardpointsError, OSError):
    """An output cannot be written: refused before the work (the same file as an input, a
    device, a missing folder...) or failed while writing. The message names the user's path."""
