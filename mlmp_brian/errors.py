"""Errors for bad user input.

Every problem a user can cause (a malformed file, an unknown key, a wrong unit,
an equation that does not parse) raises :class:`InputError`, which names the
file, the key or line, and what was expected.  The command line turns it into one
message on stderr and exit status 2.
"""


class InputError(Exception):
    """A user-supplied file, option or value is invalid.

    Parameters
    ----------
    message : str
        What is wrong and what was expected.
    source : str, optional
        The file (or option) the problem is in.
    key : str, optional
        The key, parameter name or line number inside ``source``.
    """

    def __init__(self, message, source=None, key=None):
        self.message = message
        self.source = None if source is None else str(source)
        self.key = None if key is None else str(key)
        super().__init__(self.__str__())

    def __str__(self):
        where = ""
        if self.source and self.key:
            where = f"{self.source}: {self.key}: "
        elif self.source:
            where = f"{self.source}: "
        elif self.key:
            where = f"{self.key}: "
        return where + self.message


class SimulationFailed(RuntimeError):
    """A simulation stopped because its state became invalid (NaN, explosion)."""

    def __init__(self, reason, time_s=None):
        self.reason = reason
        self.time_s = time_s
        super().__init__(reason if time_s is None else f"{reason} (t = {time_s:.3f} s)")
