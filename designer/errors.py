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

    #: what the CLI's line calls it: ``designer: invalid spec: <key>: <message>``
    kind = "invalid spec"
    #: further keys this error already accounts for (a misspelt key covers the required key it
    #: misspells: reporting that one missing too would say the same thing twice)
    covers: tuple[str, ...] = ()

    def __init__(self, key: str, message: str):
        self.key = printable(key)  # a key is spec text: a TOML key may hold a newline
        self.message = printable(" ".join(str(message).split()))  # always one line
        super().__init__(f"{key}: {self.message}")

    def line(self) -> str:
        """The one line the CLI prints for this error (without the program's name)."""
        return f"{self.kind}: {self.key}: {self.message}"


class SpecFileError(SpecError):
    """A spec file that cannot be read (missing, a directory, unreadable), exit 2: a missing one is
    said so (``no such file``), the others keep the invalid spec's line with the key ``spec``.

    Parameters
    ----------
    name : str
        The path as the user gave it.
    message : str
        Why it cannot be read, e.g. ``"no such file"``.
    """

    def __init__(self, name: str, message: str):
        self.path = printable(repr(str(name)))
        self.reason = message
        # the key of every error about the spec as a whole; the message as it always read
        super().__init__("spec", f"cannot read {self.path}: {message}")

    def line(self) -> str:
        """``no such file: 'x.toml'`` for a missing file; else the invalid spec's line, key ``spec``:
        ``invalid spec: spec: cannot read 'x': why`` (a directory, a FIFO, a device)."""
        if self.reason == NO_SUCH_FILE:
            return f"{NO_SUCH_FILE}: {self.path}"
        return super().line()


#: the message of :class:`SpecFileError` for a path that does not exist
NO_SUCH_FILE = "no such file"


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
