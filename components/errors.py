"""Errors raised by the plain-Python models and control laws.

They carry the name of the parameter or variable at fault so that the FMU adapter can turn them
into an FMI log message naming it, and the in-process reference can report them the same way.
"""


class ComponentError(ValueError):
    """Base class of every error a component raises on bad data."""

    def __init__(self, message, variable=None):
        super().__init__(message)
        self.variable = variable


class ParameterError(ComponentError):
    """A parameter is outside its physical range (a negative mass, a zero length, ...)."""


class InputError(ComponentError):
    """An input is not finite, or outside the range the model accepts."""


class WorkspaceError(ComponentError):
    """A Cartesian point the Delta robot cannot reach, or a singular configuration."""
