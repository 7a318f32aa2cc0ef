"""Exceptions raised by ``synth``.

Every message names where the problem is (a key path such as
``base.scenarios[0].modes[0].mass``), what is wrong and how to fix it, on one line.
"""

from __future__ import annotations

__all__ = ["SynthError", "ProblemError", "DesignError", "one_line"]


class SynthError(Exception):
    """Base class of the errors ``synth`` raises on purpose; the message is kept on one printable line."""

    def __init__(self, message: str = "", *rest):
        super().__init__(one_line(str(message)), *rest)


def one_line(text: str, limit: int | None = None) -> str:
    """``text`` as one printable line of at most ``limit`` characters (default :data:`synth.limits.MAX_ERROR_LINE`).

    Line breaks and other unprintable characters (e.g. from a key of the input) are
    escaped; a longer text keeps its first two thirds and its last third (where the fix
    is said) around ``" ... "``.

    Examples
    --------
    >>> one_line("a\nb")
    'a\\nb'
    >>> len(one_line("x" * 100_000))
    300
    """
    from synth.limits import MAX_ERROR_LINE

    limit = MAX_ERROR_LINE if limit is None else limit
    if not text.isprintable():
        text = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    if len(text) <= limit:
        return text
    keep = limit - len(" ... ")
    head = (2 * keep) // 3
    return f"{text[:head]} ... {text[len(text) - (keep - head) :]}"


class ProblemError(SynthError, ValueError):
    """A problem file or dictionary that cannot be used as it stands.

    Parameters
    ----------
    path : str
        Key path of the offending entry, e.g. ``servo.alpha.min``; empty for the
        whole document.
    what : str
        What is wrong, including the value found where useful.
    fix : str
        How to make it right.
    """

    def __init__(self, path: str, what: str, fix: str = ""):
        self.path = path
        self.what = what
        self.fix = fix
        where = f"{path}: " if path else ""
        tail = f"; {fix}" if fix else ""
        super().__init__(f"{where}{what}{tail}")


class DesignError(SynthError, ValueError):
    """A controller file or design that is malformed or does not fit its problem."""
