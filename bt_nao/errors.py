"""Error types shared by every layer.

``InputError`` is bad input from a user or a file (a malformed room, a corrupt PGM, a bad tree):
the command line turns it into exit code 2 and a one-line message naming the file, line and field.
It subclasses ``ValueError`` so library callers can catch it the ordinary way.
"""


class InputError(ValueError):
    """Bad input; the message names the file, line and field where known."""
