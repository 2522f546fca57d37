"""Exceptions raised by pfnav for bad input and failed solves."""


class InputError(ValueError):
    """Input that pfnav cannot use; the message names the value and what was expected."""


class InfeasibleProblemError(RuntimeError):
    """The convex program has no solution; carries the solver's status."""

    def __init__(self, message: str, status: str):
        super().__init__(message)
        self.status = status
