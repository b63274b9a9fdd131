"""The files of a run directory, read as input like any other: inside the run, regular, bounded.

A run directory is written by Sixcal, but what reads it later (``rig certificate``, ``rig show``,
``rig runs --repair``, the TUI's History) cannot tell a damaged or crafted copy from a real one: an
alias bomb in ``procedure.yaml``, a result nested 100,000 levels deep, a NaN scale factor, a journal
that names ``../other_run/results/...``, a ``data/`` symlink to a file elsewhere, a FIFO where a file
should be. So the readers open a run's files through here:

- the file's real path (symlinks followed) lies inside the run directory, or inside the folder of it
  the file belongs in (``results/``, ``data/``), and it is a regular file: a FIFO or device is never
  opened (one blocks for ever, another acts);
- it is read up to a limit; JSON nests at most :data:`MAX_JSON_DEPTH` levels, and the JSON a
  certificate is made of holds finite numbers only (Sixcal writes a result's NaN as null);
- the YAML files are read with the limits of procedure files (:mod:`rig.limits`).

A refusal is a :class:`RunFileError`: located (the file, and its line and column where there is one),
and a ValueError as well, so the handlers that keep one bad run from stopping the others still apply.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from rig.diagnostics import Diagnostic, DiagnosticError, Mark
from rig.limits import DEFAULT_LIMITS, InputLimits
from rig.text_file import byte_mark, not_regular, read_bounded
from rig.yaml_source import load_yaml_data

#: nesting of a run's JSON: the procedure files' bound (a result nests 5 levels, a journal line 3)
MAX_JSON_DEPTH = DEFAULT_LIMITS.max_yaml_depth
#: one result or certificate file (the largest, a six-channel PSD result, is about 3 MB)
MAX_JSON_BYTES = 64 << 20
#: run.json (a few hundred bytes)
MAX_META_BYTES = 1 << 20
#: one journal line (a few hundred bytes; an analysis or error line a few kB)
MAX_JOURNAL_LINE = 1 << 20
#: a run's own procedure.yaml is the whole unrolled plan, far bigger than a procedure file may be
#: (a lab may raise max_plan_steps); Sixcal writes it from JSON data, so it never has an alias
RUN_PLAN_LIMITS = InputLimits(max_file_bytes=1 << 30, max_yaml_nodes=50_000_000, max_yaml_aliases=0)


class RunFileError(DiagnosticError, ValueError):
    """A file of a run directory that cannot be used, with its place."""

    @classmethod
    def at(cls, file: str | Path, message: str, mark: Mark | None = None) -> RunFileError:
        return cls([Diagnostic(mark or Mark(str(file), 1, 1), message)])


def inside(run_dir: Path, rel: str | Path, *, folder: str = "", role: str = "file") -> Path:
    """``run_dir / rel``, once its real path is known to be a regular file inside ``run_dir / folder``.

    The path is returned as given (messages show what the operator typed); ``role`` names the file
    in a refusal (``result named in the journal``).
    """
    shown = run_dir / rel
    try:
        root = run_dir.resolve(strict=True)
        top = (root / folder).resolve(strict=True)
        real = shown.resolve(strict=True)
        mode = real.stat().st_mode
    except FileNotFoundError:
        raise RunFileError.at(shown, f"{role} is missing") from None
    except (OSError, RuntimeError, ValueError) as exc:  # a symlink loop, a NUL byte in the name
        raise RunFileError.at(shown, f"{role} cannot be read: {getattr(exc, 'strerror', None) or exc}") from None
    if not top.is_relative_to(root) or not real.is_relative_to(top):
        where = f"{run_dir / folder}/" if folder else f"the run directory {run_dir}"
        raise RunFileError.at(shown, f"{role} leads out of {where} (to {real}): refused")
    if (why := not_regular(mode)) is not None:
        raise RunFileError.at(shown, f"{role} is {why}")
    return shown


def read_run_bytes(run_dir: Path, rel: str | Path, *, limit: int, folder: str = "", role: str = "file") -> bytes:
    """The bytes of a run's file (see :func:`inside`), at most ``limit``."""
    path = inside(run_dir, rel, folder=folder, role=role)
    try:
        return read_bounded(path, str(path), limit, limit_name="the limit of a run's file")
    except DiagnosticError as exc:
        raise RunFileError(exc.diagnostics) from None


def load_run_json(run_dir: Path, rel: str | Path, *, limit: int = MAX_JSON_BYTES, folder: str = "",
                  role: str = "file", finite: bool = True) -> Any:
    """A run's JSON file (see :func:`inside` and :func:`parse_json`)."""
    data = read_run_bytes(run_dir, rel, limit=limit, folder=folder, role=role)
    return parse_json(data, str(run_dir / rel), finite=finite)


def load_run_yaml(run_dir: Path, rel: str, *, limits: InputLimits = DEFAULT_LIMITS) -> Any:
    """A run's YAML file as plain data, read within ``limits`` (the procedure files' by default)."""
    path = inside(run_dir, rel)
    return load_yaml_data(path, limits=limits)


def data_files(run_dir: Path, folder: str = "data") -> list[Path]:
    """Every file of the run's ``folder`` tree (none without one), sorted; each a regular file whose
    real path lies inside that tree (see :func:`inside`: a symlink out of it, or a FIFO, is refused)."""
    top = run_dir / folder
    if not top.exists() and not top.is_symlink():
        return []
    out = []

    def refuse(exc: OSError) -> None:
        raise RunFileError.at(exc.filename or top, f"cannot be read: {exc.strerror or exc}")

    for here, dirs, files in os.walk(top, onerror=refuse):
        # os.walk does not go into a symlinked folder, it lists it: checked as the files are
        names = files + [d for d in dirs if Path(here, d).is_symlink()]
        out += [inside(run_dir, Path(here, n).relative_to(run_dir), folder=folder, role="data file") for n in names]
    return sorted(out)


# ------------------------------------------------------------------------------------------ JSON
class _NotFinite(ValueError):
    pass


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _NotFinite(text)
    return value


def _refuse_constant(text: str) -> float:
    raise _NotFinite(text)


def parse_json(data: bytes, name: str, *, finite: bool = True, first_line: int = 1) -> Any:
    """``data`` as JSON nested at most :data:`MAX_JSON_DEPTH` levels; with ``finite``, a NaN or an
    infinite number (``NaN``, ``Infinity``, ``1e999``) is refused. ``name``: the file, as shown."""
    deep = too_deep(data)
    if deep is not None:
        raise RunFileError.at(name, f"nested more than {MAX_JSON_DEPTH} levels deep: not a file Sixcal wrote",
                              byte_mark(name, data, deep, first_line))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RunFileError.at(name, "not UTF-8 text: the file is damaged",
                              byte_mark(name, data, exc.start, first_line)) from None
    hooks: dict[str, Any] = {"parse_float": _finite_float, "parse_constant": _refuse_constant} if finite else {}
    try:
        return json.loads(text, **hooks)
    except _NotFinite as exc:
        pos = _first_non_finite(data)
        raise RunFileError.at(name, f"{exc} is not a finite number: the file is damaged or was not written by Sixcal",
                              byte_mark(name, data, pos, first_line)) from None
    except json.JSONDecodeError as exc:
        raise RunFileError.at(name, f"not valid JSON: {exc.msg}",
                              Mark(name, exc.lineno + first_line - 1, exc.colno)) from None
    except ValueError as exc:  # an integer of more than 4300 digits
        raise RunFileError.at(name, f"not valid JSON: {exc}") from None


# a JSON string, or a bracket outside one (a string is matched whole, so the brackets in it are not)
_TOKENS = re.compile(rb'"(?:[^"\\]|\\.)*"|[\[\]{}]', re.DOTALL)
_NUMBERS = re.compile(rb'"(?:[^"\\]|\\.)*"|-?(?:Infinity|NaN)|-?\d+(?:\.\d+)?(?:[eE][+-]?\d+)?', re.DOTALL)


def too_deep(data: bytes, limit: int = MAX_JSON_DEPTH) -> int | None:
    """The offset of the first ``[`` or ``{`` of ``data`` nested deeper than ``limit``, or None.

    The count of brackets settles almost every line of a journal at the speed of ``bytes.count``
    (there are fewer than ``limit``); only a file with more of them is scanned.
    """
    if data.count(b"[") + data.count(b"{") <= limit:
        return None
    depth = 0
    for m in _TOKENS.finditer(data):
        c = data[m.start()]
        if c in b"[{":
            depth += 1
            if depth > limit:
                return m.start()
        elif c in b"]}":
            depth -= 1
    return None


def _first_non_finite(data: bytes) -> int:
    for m in _NUMBERS.finditer(data):
        token = m.group()
        if not token.startswith(b'"') and not math.isfinite(float(token.decode())):
            return m.start()
    return 0


def non_finite(data: Any, path: str = "") -> str | None:
    """Where in ``data`` (plain data: dicts, lists, numbers) the first NaN or infinite number is, as
    ``results[0].primary.scale_factor``; None when every number is finite."""
    stack: list[tuple[str, Any]] = [(path, data)]
    while stack:
        where, value = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            return where or "the value"
        if isinstance(value, dict):
            stack.extend((f"{where}.{k}" if where else str(k), v) for k, v in reversed(value.items()))
        elif isinstance(value, list | tuple):
            stack.extend((f"{where}[{i}]", v) for i, v in reversed(list(enumerate(value))))
    return None


M = TypeVar("M", bound=BaseModel)


def validated(model: type[M], data: Any, name: str | Path, where: str = "", *, what: str = "") -> M:
    """``data`` of the run's file ``name`` as ``model`` (``where``: the key path of ``data`` in the
    file); a mismatch is a RunFileError naming the file, the key and ``what`` was expected (by
    default the model's name)."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        problem = next(validation_problems(exc))
        raise RunFileError.at(name, f"not a {what or model.__name__}: {where}{problem}") from None


def validation_problems(exc: ValidationError) -> Iterator[str]:
    """A pydantic error as ``key.path: message`` lines (JSON keeps no positions: the key is the place)."""
    for e in exc.errors():
        where = ".".join(str(p) for p in e["loc"])
        yield f"{where}: {e['msg']}" if where else str(e["msg"])


# ---------------------------------------------------------------------------------------- run.json
class RunMeta(BaseModel):
    """``run.json``: what ``rig run`` recorded about the run."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)

    run_id: str
    sensor: str
    speed: float | None = Field(None, gt=0)  # None: the simulated run was uncapped (no --speed)
    seed: int = 0
    procedure_file: str = ""  # the procedure as given to `rig run` (outside the run)


def load_meta(run_dir: Path) -> RunMeta:
    """The run's ``run.json``, validated."""
    name = str(run_dir / "run.json")
    data = load_run_json(run_dir, "run.json", limit=MAX_META_BYTES, finite=False)
    if not isinstance(data, dict):
        raise RunFileError.at(name, "run.json must be a JSON object")
    try:
        return RunMeta.model_validate(data)
    except ValidationError as exc:
        raise RunFileError([Diagnostic(Mark(name, 1, 1), p) for p in validation_problems(exc)]) from None


__all__ = [
    "MAX_JOURNAL_LINE", "MAX_JSON_BYTES", "MAX_JSON_DEPTH", "RUN_PLAN_LIMITS", "RunFileError", "RunMeta",
    "data_files", "inside", "load_meta", "load_run_json", "load_run_yaml", "non_finite", "parse_json", "read_run_bytes",
    "too_deep", "validated", "validation_problems",
]
