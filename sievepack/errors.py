"""User-facing errors. The CLI prints their message on one line and exits with status 2."""
from gsd.errors import GsdInputError
from postproc.errors import PostprocError


class SievepackError(Exception):
    """Bad input or a failed run, with a message that names the file, key or row and the rule."""


USER_ERRORS = (SievepackError, GsdInputError, PostprocError)


class Interrupted(Exception):
    """Ctrl-C during a run: the solver was stopped and the partial outputs kept. The CLI prints the
    message on one line and exits with status 130 (128 + SIGINT, the shell's convention)."""
