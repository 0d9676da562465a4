"""One exception type for bad specimen input (dumps, sphere files, run directories) and failed analyses.

The message names the file, line or key and the rule broken; sievepack's CLI prints it on
one line and exits with status 2, as for every user error.
"""


class PostprocError(Exception):
    """A specimen that cannot be read or measured, with a message that names the file and the rule."""
