"""The project's exception root.

Every error that a user can cause (bad input file, bad parameter, impossible request,
a run that diverged) derives from :class:`SSIError`; the command line prints its message
on one line and exits with status 2.  Anything else that escapes is a bug.  Messages
speak of parameters by their names in the library (``step``, ``order``, ...); the command
line adds its flag names where they differ.
"""


class SSIError(Exception):
    """A user-facing error of the project (bad input, impossible request, divergence)."""
