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


def require_number(name, value):
    """``value`` as a float, or :class:`ParameterError` naming ``name`` if it is not a number.

    Booleans are refused (``True`` is an ``int`` to Python, not a length or a mass).
    """
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name} must be a number, got {value!r}", name)
    return float(value)
