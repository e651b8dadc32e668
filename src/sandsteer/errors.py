"""Errors that reach a user as one line and exit status 2."""


class InputError(ValueError):
    """Bad input from a user: a file, a flag or a parameter. The message names what and where."""


class MeshError(InputError):
    """A mesh that cannot be used: open, inconsistently oriented, degenerate, not finite, or of
    implausible size."""


class SweepError(RuntimeError):
    """A sweep that cannot go on for a reason outside its inputs (workers that cannot start):
    one line and exit status 1."""
