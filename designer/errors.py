"""Exceptions that the command line turns into one line and an exit code."""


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
        self.key = key
        self.message = " ".join(str(message).split())  # always one line
        super().__init__(f"{key}: {self.message}")


class DesignerError(Exception):
    """A failure that is not the spec's fault (missing compiler, unreadable directory...).

    The CLI prints it as one line and exits 1.
    """
