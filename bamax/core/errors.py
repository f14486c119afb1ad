"""The one exception family for bad input.

Anything a user can get wrong (a size, an agent count, a file, a checkpoint) raises a
:class:`BamaxError` with a message that says what is wrong; the CLI turns it into a
single ``error: ...`` line and exit status 2. It subclasses :class:`ValueError` so
Python callers can catch it the usual way.
"""


class BamaxError(ValueError):
    """Bad input, described in words a user can act on."""


class MazeError(BamaxError):
    """A maze (generated shape or loaded file) breaks a rule of SPEC section 2."""


class CheckpointError(BamaxError):
    """A policy checkpoint is missing, corrupt, or of the wrong architecture."""
