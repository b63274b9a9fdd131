"""Structural expansion of a procedure: files and their headers, the step list, ``segment``,
``repeat``, ``for_each`` and ``include`` unrolled into a flat list of actions, each action step handed
to its plain or instrument resolver."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from rig.config import RigConfig
from rig.names import label_problem
from rig.procedure.instrument_steps import InstrumentSteps
from rig.procedure.plain_steps import PlainSteps
from rig.procedure.plan import SegmentArgs
from rig.procedure.resolution import Skip, Stop, short
from rig.procedure.schema import (
    PLAIN_ACTIONS,
    RESUME_RULES,
    STEP_OPTIONS,
    ParameterSpec,
    ProcedureFile,
    convert_parameter,
)
from rig.yaml_source import DiagnosticError, Loc, Mark, SourceDoc, load_yaml, pydantic_diagnostics


class Expansion(PlainSteps, InstrumentSteps):
    """A whole procedure resolution: files, structure and every kind of step."""

    def resolve_file(
        self,
        path: Path,
        overrides: dict[str, tuple[Any, Mark, bool]],
        include_mark: Mark | None = None,
        display: str | None = None,
    ) -> ProcedureFile | None:
        try:
            doc = load_yaml(path, display=display, limits=self.limits)
        except DiagnosticError as exc:
            self.diagnostics.extend(exc.diagnostics)
            return None
        if not isinstance(doc.data, dict):
            self.error(doc.mark(()), "a procedure file must be a mapping with 'procedure' and 'steps'")
            return None
        try:
            header = ProcedureFile.model_validate(doc.data)
        except ValidationError as exc:
            self.diagnostics.extend(pydantic_diagnostics(doc, exc))
            return None

        env = self.parameters(doc, header.parameters, overrides, include_mark)
        # without --sensor (validate) a visible placeholder, not a hole in "Mount sensor  on ..."
        env.setdefault("sensor", self.sensor.serial if self.sensor else "<SERIAL>")
        for i, name in enumerate(header.requires):
            if name not in self.rig.instruments:
                self.error(
                    doc.mark(("requires", i)),
                    f"unknown instrument '{name}' (rig '{self.rig.name}' has {', '.join(self.rig.instruments)})",
                )
        self.stack.append(path.resolve())
        try:
            self.walk(doc, ("steps",), doc.data["steps"], env, set(header.requires))
        finally:
            self.stack.pop()
        return header

    def walk(self, doc: SourceDoc, loc: Loc, steps: Any, env: dict[str, Any], requires: set[str]) -> None:
        if not isinstance(steps, list):
            self.error(doc.mark(loc), "'steps' must be a list of steps")
            return
        for i, item in enumerate(steps):
            self.spend(doc.mark((*loc, i)))
            self.step(doc, (*loc, i), item, env, requires)

    def step(self, doc: SourceDoc, loc: Loc, item: Any, env: dict[str, Any], requires: set[str]) -> None:
        if isinstance(item, str):
            item = {item: None}
        if not isinstance(item, dict) or not item:
            self.error(doc.mark(loc), "a step must be a mapping with one action, e.g. '- wait: 10 s'")
            return
        actions = [k for k in item if k not in STEP_OPTIONS]
        if len(actions) != 1:
            what = ", ".join(actions) if actions else "none"
            self.error(doc.mark(loc), f"a step must have exactly one action (found: {what})")
            return
        name = actions[0]
        resume = item.get("resume", "continue")
        if resume not in RESUME_RULES:
            self.error(doc.mark((*loc, "resume")), f"unknown resume rule '{resume}' (rules: {', '.join(RESUME_RULES)})")
            resume = "continue"
        bloc = (*loc, name)
        body = item[name]
        handler = {
            "wait": self.do_wait,
            "record": self.do_record,
            "prompt": self.do_prompt,
            "segment": self.do_segment,
            "repeat": self.do_repeat,
            "for_each": self.do_for_each,
            "analyze": self.do_analyze,
            "include": self.do_include,
        }.get(name)
        if handler is None and "." not in name:
            self.error(
                doc.mark(loc, key=True),
                f"unknown action '{name}' (actions: {', '.join(PLAIN_ACTIONS)}, or INSTRUMENT.ACTION)",
            )
            return
        try:
            if handler is not None:
                handler(doc, bloc, body, env, requires, resume)
            else:
                self.do_instrument(doc, loc, name, body, env, requires, resume)
        except Skip:
            return

    def do_segment(self, doc: SourceDoc, loc: Loc, body: Any, env: dict, requires: set, resume: str) -> None:
        if not isinstance(body, dict) or "label" not in body or "steps" not in body:
            self.error(doc.mark(loc), "'segment' needs 'label' and 'steps'")
            return
        extra = set(body) - {"label", "steps"}
        for k in sorted(extra):
            self.error(doc.mark((*loc, k), key=True), f"unknown key '{k}'")
        label = str(self.substitute(doc, (*loc, "label"), body["label"], env))
        if (problem := label_problem(label)) is not None:  # filled in: a --set value can add '..'
            self.error(doc.mark((*loc, "label")), f"label: {problem}")
        self.emit(doc, loc, "segment_start", args=SegmentArgs(label=label), description=label)
        self.segments.append(label)
        self.walk(doc, (*loc, "steps"), body["steps"], env, requires)
        self.segments.pop()
        self.emit(doc, loc, "segment_end", args=SegmentArgs(label=label), description=label)

    def do_repeat(self, doc: SourceDoc, loc: Loc, body: Any, env: dict, requires: set, resume: str) -> None:
        if not isinstance(body, dict) or "count" not in body or "steps" not in body:
            self.error(doc.mark(loc), "'repeat' needs 'count' and 'steps'")
            return
        for k in sorted(set(body) - {"count", "steps", "as"}):
            self.error(doc.mark((*loc, k), key=True), f"unknown key '{k}'")
        count = self.substitute(doc, (*loc, "count"), body["count"], env)
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            self.error(doc.mark((*loc, "count")), f"'count' must be a whole number >= 0, got {short(repr(count))}")
            return
        if count > self.limits.max_repeat_count:
            self.error(doc.mark((*loc, "count")), f"repeat count {short(str(count))} is above {self.limits.max_repeat_count} "
                       "(limits.max_repeat_count in the rig file)")
            return
        var = str(body.get("as", "i"))
        for n in range(count):
            self.spend(doc.mark(loc))
            self.walk(doc, (*loc, "steps"), body["steps"], {**env, var: n + 1}, requires)
            if self.diagnostics and n > 0:
                break  # the same mistake once is enough

    def do_for_each(self, doc: SourceDoc, loc: Loc, body: Any, env: dict, requires: set, resume: str) -> None:
        if not isinstance(body, dict) or not {"var", "values", "steps"} <= set(body):
            self.error(doc.mark(loc), "'for_each' needs 'var', 'values' and 'steps'")
            return
        for k in sorted(set(body) - {"var", "values", "steps", "type"}):
            self.error(doc.mark((*loc, k), key=True), f"unknown key '{k}'")
        values = self.substitute(doc, (*loc, "values"), body["values"], env)
        if not isinstance(values, list):
            self.error(doc.mark((*loc, "values")), f"'values' must be a list, got {values!r}")
            return
        kind = body.get("type")
        for j, raw in enumerate(values):
            value = raw
            if kind is not None:
                try:
                    value = convert_parameter(ParameterSpec(type=str(kind)), raw, from_text=False)
                except ValueError as exc:
                    self.error(doc.mark((*loc, "values", j)), str(exc))
                    continue
            before = len(self.diagnostics)
            self.walk(doc, (*loc, "steps"), body["steps"], {**env, str(body["var"]): value}, requires)
            if len(self.diagnostics) > before and j > 0:
                break

    def do_include(self, doc: SourceDoc, loc: Loc, body: Any, env: dict, requires: set, resume: str) -> None:
        if isinstance(body, str):
            body = {"file": body}
        if not isinstance(body, dict) or "file" not in body:
            self.error(doc.mark(loc), "'include' needs a file name (include: other.yaml, or include: {file: ..., with: {...}})")
            return
        for k in sorted(set(body) - {"file", "with"}):
            self.error(doc.mark((*loc, k), key=True), f"unknown key '{k}'")
        mark = doc.mark(loc)
        fmark = doc.mark((*loc, "file"))
        raw = body["file"]
        if not isinstance(raw, str) or not raw.strip():
            self.error(fmark, "'include' needs a file name")
            return
        try:
            target = (doc.path.parent / raw).resolve()
            inside = any(target.is_relative_to(root) for root in self.roots)
            exists = inside and target.is_file()
            special = inside and not exists and target.exists()  # a FIFO or device could block the read
        except (OSError, ValueError) as exc:  # a NUL byte, a name too long, a symlink loop
            self.error(fmark, f"cannot use include '{short(raw)}': {exc}")
            return
        if not inside:
            # never opened, so nothing of a foreign file can leak into the messages
            self.error(fmark, f"include '{short(raw)}' is outside the procedure's folder {self.roots[0]} "
                       "(and the rig's include_path): not read")
            return
        if target in self.stack:
            chain = " -> ".join(p.name for p in [*self.stack, target])
            self.error(mark, f"include cycle: {chain}")
            return
        if special:
            self.error(fmark, f"include '{short(raw)}' is not a regular file: not read")
            return
        if not exists:
            self.error(fmark, f"included file not found: {short(raw)}")
            return
        if len(self.stack) >= self.limits.max_include_depth:
            self.error(mark, f"include chain longer than {self.limits.max_include_depth} files "
                       "(limits.max_include_depth in the rig file)")
            raise Stop
        self.includes += 1
        if self.includes > self.limits.max_includes:
            self.error(mark, f"more than {self.limits.max_includes} includes in one plan "
                       "(limits.max_includes in the rig file)")
            raise Stop
        with_ = body.get("with") or {}
        if not isinstance(with_, dict):
            self.error(doc.mark((*loc, "with")), "'with' must map parameter names to values")
            return
        overrides = {
            k: (self.substitute(doc, (*loc, "with", k), v, env), doc.mark((*loc, "with", k), key=True), False)
            for k, v in with_.items()
        }
        display = display_path(target)
        self.resolve_file(target, overrides, include_mark=mark, display=display)


def include_roots(path: Path, rig: RigConfig, rig_doc: SourceDoc | None) -> list[Path]:
    """The procedure's own folder, then the rig's include_path entries (relative to the rig file)."""
    base = rig_doc.path.parent if rig_doc is not None else Path.cwd()
    roots = [path.resolve().parent]
    for entry in rig.include_path:
        try:
            roots.append((base / entry).resolve())
        except (OSError, ValueError):  # pragma: no cover - a rig file naming an unusable folder
            continue
    return roots


def display_path(target: Path) -> str:
    """How an included file is named in messages: relative to the working directory when possible."""
    try:
        return os.path.relpath(target)
    except ValueError:  # another drive on Windows
        return str(target)
