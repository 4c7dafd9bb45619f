"""Error types, and the input checks, shared by every layer.

``InputError`` is bad input from a user or a file (a malformed room, a corrupt PGM, a bad tree):
the command line turns it into exit code 2 and a one-line message naming the file, line and field.
It subclasses ``ValueError`` so library callers can catch it the ordinary way.
"""

import math


class InputError(ValueError):
    """Bad input; the message names the file, line and field where known."""


def is_finite_number(value: object) -> bool:
    """Whether ``value`` is a finite int or float (a bool is not a number here: JSON's ``true``
    must not pass for 1)."""
    return not isinstance(value, bool) and isinstance(value, int | float) and math.isfinite(value)
