"""G-code commands split into words: (letter, value) pairs as pygcode reads them.

Plain lines are tokenised by one regular expression; any other line by pygcode (which gives
the same words for plain lines, ten times slower). The reader (`tpslice.gcode.reader`) also
matches the commonest commands, moves and beads, whole.
"""

from __future__ import annotations

import re

from pygcode.exceptions import GCodeWordStrError
from pygcode.words import text2words

_BARE_LETTER = re.compile(r"([A-Za-z])(?=\s|$)")
# A plain command: words separated by spaces, each a letter and a number as pygcode reads it
# (G and M: a code with at most one decimal; L, N and T: an unsigned integer; O, whose value is
# the rest of the line, never).
_PLAIN_WORD = (r"(?:[GgMm]\d+(?:\.\d)?|[LlNnTt]\d+"
               r"|[A-FH-KP-SU-Za-fh-kp-su-z]-?(?:\d+\.?\d*|\.\d+))")
_PLAIN_LINE = re.compile(f"{_PLAIN_WORD}(?:\\s+{_PLAIN_WORD})*")
# The commonest plain command: a G0 or G1 with upper-case axis and feed words, one space apart.
PLAIN_MOVE = re.compile(r"G([01])((?: [XYZEF]-?(?:\d+\.?\d*|\.\d+))+)")
_NUMBER = r"(-?(?:\d+\.?\d*|\.\d+))"
# The commonest of those: a bead, G1 X Y E, perhaps with a feed rate (which the reader's
# moves ignore).
PLAIN_BEAD = re.compile(rf"G1 X{_NUMBER} Y{_NUMBER} E{_NUMBER}(?: F(?:\d+\.?\d*|\.\d+))?")


def command_words(command: str) -> list[tuple[str, float]]:
    """(letter, value) pairs of a command, as pygcode tokenises it.

    A plain command (``G1 X10.5 Y-3 E.2``) is split at its spaces, giving the same words ten
    times faster; anything else goes to pygcode. Marlin allows a bare axis letter (``G28 X``);
    pygcode does not, so a bare letter is read as having the value 0 (the value of such a flag
    is never used).
    """
    if _PLAIN_LINE.fullmatch(command):
        return [(word[0], float(word[1:])) for word in command.upper().split()]
    try:
        words = list(text2words(command))
    except GCodeWordStrError:
        words = list(text2words(_BARE_LETTER.sub(r"\g<1>0", command)))
    return [(w.letter.upper(), float(w.value)) for w in words]


def _code_number(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else f"{value:g}"


_CODE_NAMES: dict[tuple[str, float], str] = {}


def code_name(letter: str, value: float) -> str:
    """``G1``, ``M104``, ``T0``: a command's letter and number (remembered, as few occur)."""
    name = _CODE_NAMES.get((letter, value))
    if name is None:
        name = _CODE_NAMES[(letter, value)] = f"{letter}{_code_number(value)}"
    return name
