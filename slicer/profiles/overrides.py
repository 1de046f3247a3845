"""One setting typed by the user: ``tpslice profile set`` and a run's ``--set PREFIX.KEY=VALUE``.

Both parse and check a value with `parse_setting`, so a key takes the same text everywhere.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from tpslice.errors import InputError
from tpslice.profiles.loader import Profile, did_you_mean
from tpslice.profiles.schema import SCHEMAS, ProfileKind, parse_value

#: What ``--set`` may prefix a key with, in the order a run's profiles are given.
OVERRIDE_PREFIXES = ("printer", "body-material", "trace-material", "board")


class SettingError(ValueError):
    """A setting the schema refuses.

    Attributes
    ----------
    key
        The dotted key typed.
    known
        Whether the kind's schema has ``key`` at all.
    problems
        What is wrong with the value, each to follow the key (empty when not ``known``).
    hint
        For an unknown key, the did-you-mean text ('' or '; did you mean …?').
    """

    def __init__(self, key: str, known: bool, problems: Sequence[str] = (),
                 hint: str = "") -> None:
        super().__init__(key, *problems)
        self.key = key
        self.known = known
        self.problems = tuple(problems)
        self.hint = hint


def parse_setting(kind: ProfileKind, key: str, text: str) -> Any:
    """The value ``text`` means for ``key`` of a ``kind`` profile, checked against the schema.

    Raises
    ------
    SettingError
        The key is not in the schema, or the text is not a valid value for it.
    """
    schema = SCHEMAS[kind]
    spec = schema.get(key)
    if spec is None:
        raise SettingError(key, known=False, hint=did_you_mean(key, list(schema)))
    try:
        value = parse_value(spec, text)
    except ValueError as err:
        raise SettingError(key, known=True, problems=[str(err)]) from None
    problems = spec.problems(value)
    if problems:
        raise SettingError(key, known=True, problems=problems)
    return value


def apply_overrides(settings: Sequence[str], *profiles: Profile) -> tuple[Profile, ...]:
    """Apply ``--set PREFIX.KEY=VALUE`` to the run's printer, materials and board.

    Parameters
    ----------
    settings
        The ``--set`` texts, in the order given (a later one wins).
    profiles
        The printer, body material, trace material and board (`OVERRIDE_PREFIXES` order).

    Returns
    -------
    tuple of Profile
        The four profiles with the settings applied; each set value's source is ``--set``.

    Raises
    ------
    InputError
        One line per setting that is malformed, names an unknown key or has a bad value.
    """
    current = dict(zip(OVERRIDE_PREFIXES, profiles, strict=True))
    problems = []
    for setting in settings:
        name, sep, text = setting.partition("=")
        prefix, _, key = name.strip().partition(".")
        if not sep or prefix not in current or not key:
            problems.append(f"--set {setting!r}: write PREFIX.KEY=VALUE with PREFIX one of "
                            f"{', '.join(OVERRIDE_PREFIXES)}, e.g. printer.body.infill_percent=15")
            continue
        profile = current[prefix]
        try:
            value = parse_setting(profile.kind, key, text.strip())
        except SettingError as err:
            problems.append(f"--set {setting!r}: {key} {err.problems[0]}" if err.known else
                            f"--set {setting!r}: {profile.kind} profiles have no key {key!r}"
                            f"{err.hint}")
            continue
        current[prefix] = dataclasses.replace(
            profile, values={**profile.values, key: value},
            sources={**profile.sources, key: "--set"})
    if problems:
        raise InputError(*problems)
    return tuple(current[p] for p in OVERRIDE_PREFIXES)
