"""Exceptions raised for bad user input (files, arguments, parameters).

Every error meant for a user derives from :class:`RldwaError`; the command line prints its message
as one line on stderr and exits with code 2. Programming errors stay ordinary Python exceptions.
"""

from __future__ import annotations


class RldwaError(Exception):
    """Base class of every user-facing error: the message names the problem in one line."""


class ConfigError(RldwaError, ValueError):
    """A parameter file or value is invalid (unknown key, wrong type, out of range)."""


class MapError(RldwaError, ValueError):
    """An occupancy-grid map (YAML or PGM) cannot be read or is malformed."""


class ScenarioError(RldwaError, ValueError):
    """A scenario file is malformed or physically inconsistent (route through a wall, ...)."""


class PolicyError(RldwaError, ValueError):
    """A policy file is missing, truncated or does not match the expected observation/action."""
