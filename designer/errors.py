"""Exceptions that the command line turns into one line and an exit code."""

import unicodedata


def printable(text: str) -> str:
    """``text`` with control, separator and format characters (newlines, NUL, U+2028 ...) but
    the plain space escaped, so that it prints as one line."""
    return "".join(
        c if c == " " or unicodedata.category(c)[0] not in "CZ" else c.encode("unicode_escape").decode("ascii")
        for c in str(text)
    )


class SpecError(Exception):
    """An invalid design spec: the CLI prints one line naming the key and exits 2.

    Parameters
    ----------
    key : str
        Dotted path of the offending key, e.g. ``"controller.p"``.
    message : str
        What is wrong with it, in one line.
    """

    def __init__(self, key: str, message: str):
        self.key = printable(key)  # a key is spec text: a TOML key may hold a newline
        self.message = printable(" ".join(str(message).split()))  # always one line
        super().__init__(f"{key}: {self.message}")


class SpecErrors(SpecError):
    """Several independent errors of one spec (the first is this error's ``key`` and
    ``message``); the CLI prints one line per error.

    Parameters
    ----------
    errors : list of SpecError
        The errors, in the order the spec is read.
    """

    def __init__(self, errors):
        super().__init__(errors[0].key, errors[0].message)
        self.errors = list(errors)


class DesignerError(Exception):
    """A failure that is not the spec's fault (missing compiler, unreadable directory...).

    The CLI prints it as one line and exits 1.
    """
