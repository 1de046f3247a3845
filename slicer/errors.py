"""The one exception family for problems with the user's input.

A `TpsliceError` carries one or more problems, each a complete sentence that names the file,
field or point, the bad value and what would fix it. The CLI prints one line per problem and
exits with status 2. Anything else escaping to the CLI is a bug in tpslice.
"""

from __future__ import annotations


class TpsliceError(Exception):
    """A problem with the user's input, profiles or files.

    Parameters
    ----------
    *problems
        One sentence per problem; validation collects all of them before raising.
    """

    def __init__(self, *problems: str) -> None:
        if not problems:
            raise ValueError("a TpsliceError needs at least one problem")
        self.problems: tuple[str, ...] = tuple(problems)
        super().__init__("\n".join(self.problems))


class ProfileError(TpsliceError):
    """A printer or material profile is broken or a profile command was misused."""


class CalibrationError(TpsliceError):
    """A measurements CSV cannot be fitted."""


class InputError(TpsliceError):
    """A command-line argument or input file is unusable."""


class OutputError(TpsliceError):
    """An output file cannot be written where the user asked (no folder, no space, no
    permission)."""
