"""YAML files read with the line and column of every key and value, and errors that point at them.

Procedure and rig files are validated by pydantic; this module keeps the source positions that
ruamel.yaml records so every error can say ``file:line:column: message``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError
from ruamel.yaml.comments import CommentedMap, CommentedSeq, TaggedScalar
from ruamel.yaml.error import MarkedYAMLError, YAMLError

from rig.diagnostics import Diagnostic, DiagnosticError, Mark
from rig.limits import DEFAULT_LIMITS, InputLimits
from rig.text_file import read_text
from rig.yaml_events import EventCheck, checked_yaml, failing_scalar

Loc = tuple[str | int, ...]
M = TypeVar("M", bound=BaseModel)


@dataclass
class SourceDoc:
    """A parsed YAML document as plain Python data, with the marks of its keys and values."""

    path: Path
    data: Any
    value_marks: dict[Loc, Mark] = field(default_factory=dict)
    key_marks: dict[Loc, Mark] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The file name as given (what error messages show)."""
        return str(self.path)

    def mark(self, loc: Loc, *, key: bool = False) -> Mark:
        """The mark of ``loc`` (a key path), or of its nearest ancestor that has one."""
        table = self.key_marks if key else self.value_marks
        loc = tuple(loc)
        while True:
            if loc in table:
                return table[loc]
            if key and loc in self.value_marks:
                return self.value_marks[loc]
            if not loc:
                return Mark(self.name, 1, 1)
            loc = loc[:-1]


class _Budget:
    """Counts values as they are copied out of the YAML tree: aliases can make a tiny file huge."""

    def __init__(self, limit: int, file: str) -> None:
        self.left = limit
        self.limit = limit
        self.file = file

    def spend(self, mark: Mark) -> None:
        self.left -= 1
        if self.left < 0:
            raise DiagnosticError([Diagnostic(mark, f"more than {self.limit} values after expanding aliases "
                                              "(limits.max_yaml_nodes)")])


def _line_col(lc: Any, getter: str, key: Any, fallback: Mark) -> Mark:
    # keys brought in by a '<<: *base' merge have no position of their own: use the mapping's
    try:
        line, col = getattr(lc, getter)(key)[:2]
    except (KeyError, IndexError, TypeError):
        return fallback
    return Mark(fallback.file, line + 1, col + 1)


def _plain(node: Any, loc: Loc, doc: SourceDoc, file: str, budget: _Budget) -> Any:
    here = doc.value_marks.get(loc, Mark(file, 1, 1))
    budget.spend(here)
    if isinstance(node, CommentedMap):
        out: dict[str, Any] = {}
        for key in node:
            sub = (*loc, str(key))
            doc.key_marks[sub] = _line_col(node.lc, "key", key, here)
            doc.value_marks[sub] = _line_col(node.lc, "value", key, here)
            out[str(key)] = _plain(node[key], sub, doc, file, budget)
        return out
    if isinstance(node, CommentedSeq):
        items = []
        for i, item in enumerate(node):
            sub = (*loc, i)
            doc.value_marks[sub] = _line_col(node.lc, "item", i, here)
            doc.key_marks[sub] = doc.value_marks[sub]
            items.append(_plain(item, sub, doc, file, budget))
        return items
    if hasattr(node, "isoformat"):  # YAML dates stay dates
        return node
    if isinstance(node, TaggedScalar):  # an explicit core tag such as '!!str 5'
        return _tagged(node, here)
    if isinstance(node, str):
        return str(node)
    if isinstance(node, bool) or node is None:
        return node
    if isinstance(node, int):
        return int(node)
    if isinstance(node, float):
        return float(node)
    # the core-schema tags above are all a procedure may use (the event check refuses the rest)
    raise DiagnosticError([Diagnostic(here, f"unsupported YAML value of type {type(node).__name__}")])


def _tagged(node: TaggedScalar, here: Mark) -> Any:
    tag = str(node.tag.value if hasattr(node.tag, "value") else node.tag).rsplit(":", 1)[-1]
    text = str(node.value)
    try:
        if tag == "int":
            return int(text)
        if tag == "float":
            return float(text)
        if tag == "bool":
            if text.lower() not in ("true", "false"):
                raise ValueError
            return text.lower() == "true"
        if tag == "null":
            return None
    except ValueError:
        raise DiagnosticError([Diagnostic(here, f"cannot read this value as !!{tag}")]) from None
    return text


def load_yaml(path: str | Path, *, display: str | None = None, limits: InputLimits = DEFAULT_LIMITS) -> SourceDoc:
    """Parse ``path`` within ``limits``; any problem becomes a DiagnosticError at the place it is found."""
    path = Path(path)
    name = display or str(path)
    text = read_text(path, name, limits.max_file_bytes)
    key = (name, limits, text)
    if key not in _parsed:
        if len(_parsed) >= _PARSED_MAX:
            _parsed.pop(next(iter(_parsed)))
        _parsed[key] = _parse(text, name, limits)
    return copy.deepcopy(_parsed[key])  # callers may change what they get


#: documents parsed in this process, by name, limits and text: a short campaign asks 52 times for 12
#: documents (the sensor inventory, ~60 ms with ruamel, and the rig file over and over): 0.2 s of
#: parsing instead of ~0.9 s
_parsed: dict[tuple[str, InputLimits, str], SourceDoc] = {}
_PARSED_MAX = 64


def load_yaml_data(path: str | Path, *, display: str | None = None, limits: InputLimits = DEFAULT_LIMITS) -> Any:
    """The plain data of ``path`` within ``limits``, without source positions (the fast loader).

    For files read whole that are rarely wrong, such as a run's own ``procedure.yaml``: on a
    validation error, :func:`load_yaml` reads the file again for the line and column.
    """
    name = display or str(path)
    return _load_checked(read_text(Path(path), name, limits.max_file_bytes), name, limits, "safe")


def _parse(text: str, name: str, limits: InputLimits) -> SourceDoc:
    node = _load_checked(text, name, limits, "rt")
    doc = SourceDoc(path=Path(name), data=None)
    doc.value_marks[()] = Mark(name, 1, 1)
    doc.data = _plain(node, (), doc, name, _Budget(limits.max_yaml_nodes, name))
    return doc


def _load_checked(text: str, name: str, limits: InputLimits, typ: str) -> Any:
    """``text`` loaded by a ``typ`` loader that checks every event against ``limits``; any problem a
    DiagnosticError at its place."""
    yaml = checked_yaml(EventCheck(name, limits), typ=typ)
    try:
        return yaml.load(text)
    except (DiagnosticError, RecursionError):  # a deep include chain: the plan loader reports it
        raise
    except MarkedYAMLError as exc:
        m = exc.problem_mark or exc.context_mark
        line, col = (m.line + 1, m.column + 1) if m is not None else (1, 1)
        problem = exc.problem or exc.context or "YAML syntax error"
        raise DiagnosticError([Diagnostic(Mark(name, line, col), f"YAML syntax error: {problem}")]) from None
    except YAMLError as exc:  # e.g. a control character the reader refuses
        where = Mark(name, 1, 1)
        pos = getattr(exc, "position", None)
        if isinstance(pos, int):
            before = text[:pos]
            where = Mark(name, before.count("\n") + 1, pos - (before.rfind("\n") + 1) + 1)
        reason = getattr(exc, "reason", None) or "unreadable YAML"
        raise DiagnosticError([Diagnostic(where, f"YAML error: {reason}")]) from None
    except Exception:  # noqa: BLE001 - ruamel's constructor has bugs on odd scalars (IndexError on '+_')
        raise DiagnosticError([Diagnostic(failing_scalar(text, name), "YAML error: this value "
                                          "cannot be read (quote it if it is text)")]) from None


def pydantic_diagnostics(doc: SourceDoc, exc: ValidationError, base: Loc = ()) -> list[Diagnostic]:
    """Turn a pydantic ValidationError on data from ``doc`` (at ``base``) into located diagnostics."""
    out = []
    for err in exc.errors():
        loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-")))
        full = (*base, *loc)
        kind = err["type"]
        if kind == "extra_forbidden":
            name = loc[-1] if loc else "?"
            out.append(Diagnostic(doc.mark(full, key=True), f"unknown key '{name}'"))
            continue
        if kind == "missing":
            name = loc[-1] if loc else "?"
            out.append(Diagnostic(doc.mark(full[:-1]), f"missing required key '{name}'"))
            continue
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        where = ".".join(str(p) for p in loc)
        out.append(Diagnostic(doc.mark(full), f"{where}: {msg}" if where else msg))
    return out


def validate_model(model: type[M], doc: SourceDoc, data: Any = None, base: Loc = ()) -> M:
    """Validate ``data`` (default: the whole document) as ``model``; errors carry file:line:column."""
    try:
        return model.model_validate(doc.data if data is None else data)
    except ValidationError as exc:
        raise DiagnosticError(pydantic_diagnostics(doc, exc, base)) from exc


def load_model(path: str | Path, model: type[M], what: str) -> tuple[M, SourceDoc]:
    """A YAML file that must be one mapping, validated as ``model`` (``what``: "a rig file", ...); every
    error carries file:line:column. The document is returned too, for its marks."""
    doc = load_yaml(path)
    if not isinstance(doc.data, dict):
        raise DiagnosticError([Diagnostic(Mark(doc.name, 1, 1), f"{what} must be a mapping")])
    return validate_model(model, doc), doc


__all__ = [
    "Diagnostic", "DiagnosticError", "Loc", "Mark", "SourceDoc", "load_model", "load_yaml", "load_yaml_data",
    "pydantic_diagnostics", "validate_model",
]
