"""What the YAML event stream of an input file may contain: core tags only, bounded depth and aliases.

Checked event by event as ruamel's parser yields them, so nothing is built from a refused file.
"""

from __future__ import annotations

from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.events import (
    AliasEvent,
    MappingEndEvent,
    MappingStartEvent,
    ScalarEvent,
    SequenceEndEvent,
    SequenceStartEvent,
)
from ruamel.yaml.parser import Parser, RoundTripParser

from rig.diagnostics import Diagnostic, DiagnosticError, Mark
from rig.limits import InputLimits

_CORE_TAGS = {f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "bool", "null", "map", "seq")}


def mark_of(name: str, ev: Any) -> Mark:
    """The 1-based place where event ``ev`` starts."""
    m = ev.start_mark
    return Mark(name, m.line + 1, m.column + 1)


class EventCheck:
    """Refuses, event by event as the parser yields them, what must not be built.

    Runs inside the one parse (ruamel's round-trip parser is slow: ~3 s per 300 kB here), and
    before the composer recurses into a child, so depth is bounded before it can overflow the stack.
    """

    def __init__(self, name: str, limits: InputLimits) -> None:
        self.name, self.limits = name, limits
        self.depth = self.aliases = 0

    def __call__(self, ev: Any) -> None:
        tag = getattr(ev, "tag", None)
        if tag is not None and tag not in _CORE_TAGS:
            shown = tag.replace("tag:yaml.org,2002:", "!!")
            shown = shown if len(shown) <= 60 else shown[:57] + "..."
            raise DiagnosticError([Diagnostic(mark_of(self.name, ev), f"YAML tag '{shown}' is not allowed: "
                                              "these files are plain data (mappings, lists, text, numbers)")])
        if isinstance(ev, MappingStartEvent | SequenceStartEvent):
            self.depth += 1
            if self.depth > self.limits.max_yaml_depth:
                raise DiagnosticError([Diagnostic(mark_of(self.name, ev), f"nested more than "
                                                  f"{self.limits.max_yaml_depth} levels deep (limits.max_yaml_depth)")])
        elif isinstance(ev, MappingEndEvent | SequenceEndEvent):
            self.depth -= 1
        elif isinstance(ev, AliasEvent):
            self.aliases += 1
            if self.aliases > self.limits.max_yaml_aliases:
                raise DiagnosticError([Diagnostic(mark_of(self.name, ev), f"more than {self.limits.max_yaml_aliases} "
                                                  "'*alias' references (limits.max_yaml_aliases)")])


def checked_yaml(check: EventCheck, *, typ: str = "rt") -> YAML:
    """A loader whose parser passes every event through ``check``: round-trip (``rt``, keeps the
    positions), or ``safe`` (plain data, about twice as fast: for files read whole and often)."""
    base = RoundTripParser if typ == "rt" else Parser

    class CheckedParser(base):  # type: ignore[valid-type, misc]
        def get_event(self) -> Any:
            ev = super().get_event()
            check(ev)
            return ev

    yaml = YAML(typ=typ, pure=True)
    yaml.Parser = CheckedParser
    return yaml


def failing_scalar(text: str, name: str) -> Mark:
    """Where the YAML constructor failed: the first plain scalar that cannot be built on its own."""
    try:
        for ev in YAML(typ="rt").parse(text):
            if isinstance(ev, ScalarEvent) and ev.style is None:
                try:
                    YAML(typ="rt").load(ev.value)
                except Exception:  # noqa: BLE001 - the same failure, now with a place
                    return mark_of(name, ev)
    except Exception:  # noqa: BLE001 - only a better place was sought
        pass
    return Mark(name, 1, 1)


__all__ = ["EventCheck", "checked_yaml", "failing_scalar", "mark_of"]
