"""The names that become file and directory names, and the one rule they follow.

A procedure's name and the sensor's serial make the run id (``runs/<id>/``), the serial the SEED
station of the archive and the certificate's file name, an ``analyze`` step's name its
``results/<name>.json``, and the ``segments`` pattern the default result name. A name that held a
``/`` or ``..`` would put a file outside the run directory, and one longer than the file system takes
fails hours into a run. So every such name is checked where it is written (the procedure, the sensor
inventory), and :func:`inside` checks the path again where a file is made from one.
"""

from __future__ import annotations

import re
from pathlib import Path

#: the characters a name may have, as shown in messages
NAME_CHARACTERS = "letters, digits, '.', '_', '-' and '+'"
#: longest name: a run id holds two (procedure and serial) and must stay below the 255 bytes a
#: file name may have on every file system Sixcal writes to
MAX_NAME_LENGTH = 100

_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]")
# a label is never a file name itself (its slug is, below), so it may also hold spaces: the
# '{temperature}' of '45 degC' has one
_LABEL_PART = re.compile(r"[A-Za-z0-9._+ -]+")


class UnsafeName(ValueError):
    """A name that cannot become a file name, or a path made from one that leaves its directory."""


def _shown(text: str, n: int = 40) -> str:
    return repr(text if len(text) <= n else text[: n - 3] + "...")


def name_problem(text: str) -> str | None:
    """Why ``text`` cannot be a file or directory name, or None."""
    if not text:
        return "is empty"
    if len(text) > MAX_NAME_LENGTH:
        return f"{_shown(text)} is {len(text)} characters long, more than {MAX_NAME_LENGTH}"
    if bad := _UNSAFE.search(text):
        return f"{_shown(text)} has {bad.group()!r}: a name may have only {NAME_CHARACTERS}"
    if text.startswith("."):  # '.', '..' and hidden files
        return f"{_shown(text)} starts with '.'"
    return None


def label_problem(label: str) -> str | None:
    """Why ``label`` cannot be a segment label (parts as names, joined by '/'), or None."""
    if len(label) > MAX_NAME_LENGTH:
        return f"{_shown(label)} is {len(label)} characters long, more than {MAX_NAME_LENGTH}"
    for part in label.split("/"):
        if not part:
            return f"{_shown(label)} has an empty part ('//', or '/' at an end)"
        if not _LABEL_PART.fullmatch(part):
            bad = next(c for c in part if not _LABEL_PART.fullmatch(c))
            return f"{_shown(label)} has {bad!r}: a label may have only {NAME_CHARACTERS}, spaces and '/'"
        if part.startswith("."):
            return f"{_shown(label)} has the part {_shown(part)}: a part may not start with '.'"
    return None


def check_name(text: str, what: str = "") -> str:
    """``text`` if it can be a file name; else :class:`UnsafeName` (a ValueError, so a pydantic
    validator can raise it) saying why, after ``what``."""
    if (problem := name_problem(text)) is not None:
        raise UnsafeName(f"{what} {problem}" if what else problem)
    return text


def slug(pattern: str) -> str:
    """A segment pattern as part of a file name: ``tilt/HJY/pos1/*`` -> ``tilt_HJY_pos1_all``."""
    return _UNSAFE.sub("_", pattern.replace("*", "all"))


def inside(directory: Path, name: str, what: str, suffix: str = "") -> Path:
    """``directory / (name + suffix)``, refused (:class:`UnsafeName`) unless ``name`` is a safe name
    and the path, resolved, is still inside ``directory``: the last defence where a file is made
    from a name."""
    check_name(name, what)
    path = directory / (name + suffix)
    # resolved, as includes are: a symlink in the way could still lead out
    root, target = directory.resolve(), path.resolve()
    if target == root or not target.is_relative_to(root):
        raise UnsafeName(f"{what} {_shown(name)} would be outside {directory}: refused")
    return path


__all__ = [
    "MAX_NAME_LENGTH", "NAME_CHARACTERS", "UnsafeName", "check_name", "inside", "label_problem", "name_problem",
    "slug",
]
