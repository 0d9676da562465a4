"""One exception type for bad user input, so the CLI can turn it into a one-line message."""


class GsdInputError(ValueError):
    """Bad sieve-table input. The message names the source (file or scene key), the row and the rule broken."""
