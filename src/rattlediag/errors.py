"""Exception and warning classes of rattlediag.

Every error a user can cause derives from :class:`RattleDiagError`; the CLI turns
any of them into one ``error: ...`` line and exit status 2.
"""

from __future__ import annotations

__all__ = [
    "RattleDiagError",
    "ParameterError",
    "ConfigError",
    "AudioFormatError",
    "DataFileError",
    "SolverError",
    "RattleDiagWarning",
]


class RattleDiagError(Exception):
    """Root of all rattlediag errors."""


class ParameterError(RattleDiagError, ValueError):
    """A parameter value is invalid (out of range, non-finite, wrong type)."""


class ConfigError(ParameterError):
    """A configuration file or key is invalid; the message names the key path."""


class DataFileError(RattleDiagError, ValueError):
    """A data file (CSV, NPZ, TOML, transfer function) is missing or malformed."""


class AudioFormatError(DataFileError):
    """An audio file cannot be read or holds unusable samples."""


class SolverError(RattleDiagError, RuntimeError):
    """An integrator failed (divergence, too many events, non-finite state)."""


class RattleDiagWarning(UserWarning):
    """Something the user must see, that does not stop the computation."""
