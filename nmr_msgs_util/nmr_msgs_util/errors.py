"""Errors a user can cause: reported as one line and a non-zero exit, never a traceback."""


def one_line(exc: BaseException) -> str:
    """An error message on one line (some libraries' messages span several)."""
    return ' '.join(str(exc).split())


class NmrError(Exception):
    """Base of every error a tool or node reports to its user as one line."""


class FatalError(NmrError, RuntimeError):
    """A node cannot go on (e.g. a lockstep peer stopped answering)."""


class Completed(Exception):
    """A node finished its job (e.g. the simulated duration): a clean exit, code 0."""
