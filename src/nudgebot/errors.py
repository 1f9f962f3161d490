"""The project's one exception type."""


class NudgebotError(Exception):
    """Bad input or an impossible request; the message names what was expected.

    The CLI prints it as one line on stderr and exits with code 2.
    """
