"""Text that comes from a person, a file or a model: one way in, one way out.

* **In**: ``clean_text(text, what)`` is what every entry of an instruction (``fgs run`` and
  ``fgs bench`` through the episode, ``fgs ground``, the grounders themselves) and of an object
  name (``fgs view --name``, a ``names.json``) runs. It normalises the text (Unicode NFKC; tabs,
  newlines and other white space become one space; stripped) and refuses, in one line naming
  the character and its position, text that still holds a control or format character
  (terminal escapes, NUL, bidirectional overrides, zero-width characters): such text is never
  read further, so an escape sequence inside a word cannot split it into words that match
  another object.
* **Out**: ``printable(text)`` writes every non-printable character as an escape
  (``\\x1b``, ``\\n``), so text from a file or a server shows as text, on one line. The CLI's
  error line and notes go through it; messages that quote file text call it where they are built.
* **Names that become folders**: ``name_problem(text)`` says what keeps a task or variant
  name from being a folder name fgs may create (``fgs merge`` makes ``<task>_<variant>/``):
  letters, digits and ``_ . , = + -`` only, not starting with a dot, at most 100 characters.
  So a record cannot name a folder outside the one it is merged into.
"""

from __future__ import annotations

import re
import unicodedata
from typing import Type

from fgs_core.errors import FgsError

__all__ = ["printable", "clean_text", "name_problem", "UnsafeText"]

_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.,=+-]{0,99}")


class UnsafeText(FgsError, ValueError):
    """Text refused by ``clean_text`` (an ``FgsError``: shown in one line)."""


def printable(text: object) -> str:
    """``text`` with its control characters (terminal escapes, newlines, carriage returns)
    written as escapes, so text from a file or a server shows as text, on one line."""
    return "".join(ch if ch.isprintable() else ch.encode("unicode_escape").decode("ascii") for ch in str(text))


def clean_text(text: object, what: str = "instruction", error: Type[FgsError] = UnsafeText) -> str:
    """``text`` normalised (NFKC, white space runs to one space, stripped); ``error`` (an
    ``FgsError`` class, ``UnsafeText`` by default) when it is not a string or holds a control
    or format character. An empty result is returned as "" (callers say what an empty
    instruction or name means for them)."""
    if text is None:
        return ""
    if not isinstance(text, str):
        raise error(f"the {what} must be text, got {type(text).__name__}")
    s = unicodedata.normalize("NFKC", text)
    s = " ".join(s.split())  # every white space, \t \n \r \v \f and Unicode spaces, to one space
    for i, ch in enumerate(s):
        if not ch.isprintable():
            name = unicodedata.name(ch, "").lower()
            raise error(
                f"the {what} '{printable(s)}' holds the control character {printable(ch)}{f' ({name})' if name else ''} at "
                f"position {i}; refused: write it again without it"
            )
    return s


def name_problem(text: object) -> str | None:
    """What keeps ``text`` from being a task or variant name (a folder name: letters, digits and
    ``_ . , = + -``, not starting with a dot, 1 to 100 characters), or None."""
    if not isinstance(text, str):
        return f"not a string ({type(text).__name__})"
    if _NAME.fullmatch(text) is None:
        return f"{printable(text)!r} is not a name of letters, digits and _ . , = + - (1 to 100, not starting with a dot)"
    return None
