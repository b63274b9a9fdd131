"""Loading a procedure: check everything against the rig and the sensor, and flatten it into a Plan.

Resolution walks the steps once with the parameters' values, unrolling ``repeat``/``for_each``,
inlining ``include``, and keeping track of what the rig would be doing (table height, chamber
temperature) so that durations, travel limits and temperature limits are known before anything
moves. It collects every problem it finds, each at its ``file:line:column``, and raises them
together.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from rig.config import InstrumentConfig, RigConfig, SensorSpec, reference_due_marks
from rig.kinds.base import InstrumentState, fmt_s
from rig.kinds.registry import KINDS
from rig.limits import Limits
from rig.procedure.plan import (
    Action,
    AnalyzeArgs,
    MountArgs,
    Plan,
    PromptArgs,
    RecordArgs,
    SegmentArgs,
    WaitArgs,
)
from rig.procedure.schema import (
    PLAIN_ACTIONS,
    RESUME_RULES,
    STEP_OPTIONS,
    Analyze,
    ParameterSpec,
    ProcedureFile,
    Prompt,
    Record,
    Wait,
    convert_parameter,
)
from rig.procedure.template import TemplateError, fill_template, template_fields
from rig.yaml_source import (
    Diagnostic,
    DiagnosticError,
    Loc,
    Mark,
    SourceDoc,
    load_yaml,
    pydantic_diagnostics,
)


class _Invalid:
    """The value of a parameter that already failed; steps using it are skipped, not reported again."""


class _Skip(Exception):
    pass


class _Stop(Exception):
    """A limit was hit: resolution ends here (the error is already recorded)."""


MAX_DIAGNOSTICS = 200


INVALID = _Invalid()
_WHOLE_REF = re.compile(r"^\{(\w+)\}$")
ANALYZE_SECONDS = 10.0


@dataclass
class _Resolver:
    rig: RigConfig
    rig_doc: SourceDoc | None
    sensor: SensorSpec | None
    today: date
    diagnostics: list[Diagnostic] = field(default_factory=list)
    actions: list[Action] = field(default_factory=list)
    states: dict[str, InstrumentState] = field(default_factory=dict)  # each instrument's expected state
    stack: list[Path] = field(default_factory=list)
    references_used: dict[str, Mark] = field(default_factory=dict)
    segments: list[str] = field(default_factory=list)
    roots: list[Path] = field(default_factory=list)  # the folders an include may reach
    includes: int = 0
    visited: int = 0

    @property
    def limits(self) -> Limits:
        return self.rig.limits

    # --------------------------------------------------------------------------- helpers
    def error(self, mark: Mark, message: str) -> None:
        d = Diagnostic(mark, message)
        if d in self.diagnostics[-20:]:  # a loop repeating one mistake reports it once
            return
        self.diagnostics.append(d)
        if len(self.diagnostics) >= MAX_DIAGNOSTICS:
            self.diagnostics.append(Diagnostic(mark, f"stopping after {MAX_DIAGNOSTICS} errors"))
            raise _Stop

    def spend(self, mark: Mark) -> None:
        """Count one unit of unrolling work; a plan that grows without bound stops here."""
        self.visited += 1
        if self.visited > self.limits.max_plan_steps:
            self.error(mark, f"plan too large: more than {self.limits.max_plan_steps} steps after unrolling "
                       "repeat, for_each and include (limits.max_plan_steps in the rig file)")
            raise _Stop

    def emit(self, doc: SourceDoc, loc: Loc, kind: str, **kw: Any) -> None:
        last = self.actions[-1] if self.actions else None
        self.actions.append(
            Action(
                index=last.index + last.rows if last is not None else 1,
                kind=kind,
                source=str(doc.mark(loc)),
                segments=list(self.segments),
                **kw,
            )
        )

    def substitute(self, doc: SourceDoc, loc: Loc, value: Any, env: dict[str, Any]) -> Any:
        """Replace ``{name}`` references; a string that is exactly ``{name}`` takes the typed value."""
        if isinstance(value, dict):
            return {k: self.substitute(doc, (*loc, k), v, env) for k, v in value.items()}
        if isinstance(value, list):
            return [self.substitute(doc, (*loc, i), v, env) for i, v in enumerate(value)]
        if not isinstance(value, str) or "{" not in value:
            return value
        whole = _WHOLE_REF.match(value)
        if whole:
            name = whole.group(1)
            if name not in env:
                self.error(doc.mark(loc), f"unknown parameter '{name}' in '{value}' (known: {', '.join(sorted(env))})")
                raise _Skip
            if env[name] is INVALID:
                raise _Skip
            return env[name]
        try:
            names = template_fields(value)
        except TemplateError as exc:
            self.error(doc.mark(loc), f"cannot fill in '{_short(value)}': {exc}")
            raise _Skip from None
        for name in names:
            if env.get(name) is INVALID:
                raise _Skip
            if name not in env:
                self.error(doc.mark(loc), f"unknown parameter '{name}' in '{_short(value)}' "
                           f"(known: {', '.join(sorted(env))})")
                raise _Skip
        try:
            return fill_template(value, env, max_width=self.limits.max_label_width,
                                 max_length=self.limits.max_text_length)
        except TemplateError as exc:
            self.error(doc.mark(loc), f"cannot fill in '{_short(value)}': {exc}")
            raise _Skip from None

    def validate_args(self, model: type[BaseModel], doc: SourceDoc, loc: Loc, body: Any) -> BaseModel | None:
        try:
            return model.model_validate(body if body is not None else {})
        except ValidationError as exc:
            self.diagnostics.extend(pydantic_diagnostics(doc, exc, loc))
            return None

    def check_channel(self, doc: SourceDoc, loc: Loc, channel: str | None) -> None:
        if channel is None or self.sensor is None:
            return
        if not self.sensor.is_connected(channel):
            self.error(
                doc.mark(loc),
                f"channel {channel} is 'nc' (not connected) on sensor {self.sensor.serial}",
            )

    def use_reference(self, name: str, mark: Mark) -> None:
        self.references_used.setdefault(name, mark)

    # --------------------------------------------------------------------------- files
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

    def parameters(
        self,
        doc: SourceDoc,
        specs: dict[str, ParameterSpec],
        overrides: dict[str, tuple[Any, Mark, bool]],
        include_mark: Mark | None,
    ) -> dict[str, Any]:
        env: dict[str, Any] = {}
        for name, (_, mark, _) in overrides.items():
            if name not in specs:
                known = ", ".join(specs) or "none"
                self.error(mark, f"unknown parameter '{name}' (this procedure's parameters: {known})")
        for name, spec in specs.items():
            if name in overrides:
                raw, mark, from_text = overrides[name]
            elif spec.default is not None:
                raw, mark, from_text = spec.default, doc.mark(("parameters", name, "default")), False
            else:
                where = include_mark or doc.mark(("parameters", name), key=True)
                how = "give it in the include's 'with:'" if include_mark else f"give it with --set {name}=..."
                self.error(where, f"missing required parameter '{name}' ({how})")
                env[name] = INVALID
                continue
            try:
                value = convert_parameter(spec, raw, from_text=from_text)
            except ValueError as exc:
                self.error(mark, f"parameter '{name}': {exc}")
                env[name] = INVALID
                continue
            if spec.type == "channel":
                self.check_channel_mark(mark, value)
            env[name] = value
        return env

    def check_channel_mark(self, mark: Mark, channel: str) -> None:
        if self.sensor is not None and not self.sensor.is_connected(channel):
            self.error(mark, f"channel {channel} is 'nc' (not connected) on sensor {self.sensor.serial}")

    # --------------------------------------------------------------------------- steps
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
        except _Skip:
            return

    def do_wait(self, doc: SourceDoc, loc: Loc, body: Any, env: dict, requires: set, resume: str) -> None:
        body = self.substitute(doc, loc, body, env)
        args = self.validate_args(Wait, doc, loc, body if isinstance(body, dict) else {"duration": body})
        if isinstance(args, Wait):
            self.emit(doc, loc, "wait", args=WaitArgs(duration=args.duration), duration=args.duration,
                      description=f"wait {fmt_s(args.duration)}", resume=resume)

    def do_record(self, doc: SourceDoc, loc: Loc, body: Any, env: dict, requires: set, resume: str) -> None:
        body = self.substitute(doc, loc, body, env)
        args = self.validate_args(Record, doc, loc, body if isinstance(body, dict) else {"duration": body})
        if not isinstance(args, Record):
            return
        if "imu" not in requires:
            self.error(doc.mark(loc, key=True), "'record' needs the imu: add it to 'requires'")
        # a labelled record is one action: it opens and closes its own segment
        self.emit(doc, loc, "record", args=RecordArgs(duration=args.duration, label=args.label),
                  duration=args.duration, description=f"record {fmt_s(args.duration)}", resume=resume)

    def do_prompt(self, doc: SourceDoc, loc: Loc, body: Any, env: dict, requires: set, resume: str) -> None:
        body = self.substitute(doc, loc, body, env)
        args = self.validate_args(Prompt, doc, loc, body if isinstance(body, dict) else {"message": body})
        if not isinstance(args, Prompt):
            return
        mount: MountArgs | None = None
        if args.mount is not None:
            self.check_channel(doc, (*loc, "mount", "axis"), args.mount.axis)
            mount = MountArgs(**args.mount.model_dump())
        self.emit(doc, loc, "prompt", args=PromptArgs(message=args.message, choices=args.choices, mount=mount),
                  description=f"{args.message} [{'/'.join(args.choices)}]", resume=resume)

    def do_segment(self, doc: SourceDoc, loc: Loc, body: Any, env: dict, requires: set, resume: str) -> None:
        if not isinstance(body, dict) or "label" not in body or "steps" not in body:
            self.error(doc.mark(loc), "'segment' needs 'label' and 'steps'")
            return
        extra = set(body) - {"label", "steps"}
        for k in sorted(extra):
            self.error(doc.mark((*loc, k), key=True), f"unknown key '{k}'")
        label = self.substitute(doc, (*loc, "label"), body["label"], env)
        label = str(label)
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
            self.error(doc.mark((*loc, "count")), f"'count' must be a whole number >= 0, got {_short(repr(count))}")
            return
        if count > self.limits.max_repeat_count:
            self.error(doc.mark((*loc, "count")), f"repeat count {_short(str(count))} is above {self.limits.max_repeat_count} "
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

    def do_analyze(self, doc: SourceDoc, loc: Loc, body: Any, env: dict, requires: set, resume: str) -> None:
        body = self.substitute(doc, loc, body, env)
        args = self.validate_args(Analyze, doc, loc, body if isinstance(body, dict) else {"method": body})
        if not isinstance(args, Analyze):
            return
        self.check_channel(doc, (*loc, "channel"), args.channel)
        for j, ch in enumerate(args.channels or []):
            self.check_channel(doc, (*loc, "channels", j), ch)
        desc = args.method + (f" {args.channel}" if args.channel else "") + (f" on {args.segments}" if args.segments else "")
        self.emit(doc, loc, "analyze", args=AnalyzeArgs(**args.model_dump()), duration=ANALYZE_SECONDS,
                  description=desc, resume=resume)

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
            self.error(fmark, f"cannot use include '{_short(raw)}': {exc}")
            return
        if not inside:
            # never opened, so nothing of a foreign file can leak into the messages
            self.error(fmark, f"include '{_short(raw)}' is outside the procedure's folder {self.roots[0]} "
                       "(and the rig's include_path): not read")
            return
        if target in self.stack:
            chain = " -> ".join(p.name for p in [*self.stack, target])
            self.error(mark, f"include cycle: {chain}")
            return
        if special:
            self.error(fmark, f"include '{_short(raw)}' is not a regular file: not read")
            return
        if not exists:
            self.error(fmark, f"included file not found: {_short(raw)}")
            return
        if len(self.stack) >= self.limits.max_include_depth:
            self.error(mark, f"include chain longer than {self.limits.max_include_depth} files "
                       "(limits.max_include_depth in the rig file)")
            raise _Stop
        self.includes += 1
        if self.includes > self.limits.max_includes:
            self.error(mark, f"more than {self.limits.max_includes} includes in one plan "
                       "(limits.max_includes in the rig file)")
            raise _Stop
        with_ = body.get("with") or {}
        if not isinstance(with_, dict):
            self.error(doc.mark((*loc, "with")), "'with' must map parameter names to values")
            return
        overrides = {
            k: (self.substitute(doc, (*loc, "with", k), v, env), doc.mark((*loc, "with", k), key=True), False)
            for k, v in with_.items()
        }
        display = _display_path(target)
        self.resolve_file(target, overrides, include_mark=mark, display=display)

    # --------------------------------------------------------------------------- instruments
    def do_instrument(
        self, doc: SourceDoc, loc: Loc, name: str, body: Any, env: dict, requires: set, resume: str
    ) -> None:
        inst, _, action = name.partition(".")
        kloc = loc
        if inst not in self.rig.instruments:
            self.error(
                doc.mark(kloc, key=True),
                f"unknown instrument '{inst}' in '{name}' (rig '{self.rig.name}' has {', '.join(self.rig.instruments)})",
            )
            return
        cfg = self.rig.instruments[inst]
        kind = KINDS[cfg.kind]
        if action not in kind.actions:
            self.error(
                doc.mark(kloc, key=True),
                f"unknown action '{name}' ({inst} is a {cfg.kind}; its actions: "
                + ", ".join(f"{inst}.{a}" for a in kind.actions) + ")",
            )
            return
        if inst not in requires:
            self.error(doc.mark(kloc, key=True), f"'{name}' uses instrument '{inst}', which is not listed in 'requires'")
        spec = kind.actions[action]
        bloc = (*loc, name)
        body = self.substitute(doc, bloc, body, env)
        args = self.validate_args(spec.args, doc, bloc, body if body is not None else {})
        if args is None:
            return
        for ref in spec.references:
            self.use_reference(ref, doc.mark(kloc, key=True))
        if inst not in self.states and kind.initial_state is not None:
            self.states[inst] = kind.initial_state(self.rig, cfg)
        step = _PlanStep(self, doc, bloc, inst, cfg, self.states.get(inst))
        planned = spec.plan(step, args)
        if planned is None:
            return
        state = self.states.get(inst)
        self.emit(doc, bloc, name, instrument=inst, instrument_kind=kind.name, args=planned.args,
                  duration=planned.duration, description=planned.description, resume=resume,
                  state=state.model_copy() if state is not None else None)

    # --------------------------------------------------------------------------- references
    def check_references(self) -> None:
        due_marks = reference_due_marks(self.rig_doc) if self.rig_doc is not None else {}
        rig_name = str(self.rig_doc.path) if self.rig_doc is not None else "rig"
        for name, used_at in sorted(self.references_used.items()):
            ref = self.rig.references.get(name)
            if ref is None:
                self.error(used_at, f"reference equipment '{name}' is not listed in the rig's 'references'")
                continue
            if ref.calibration_due < self.today:
                mark = due_marks.get(name, Mark(rig_name, 1, 1))
                self.error(
                    mark,
                    f"calibration of reference '{name}' ({ref.description}) expired on {ref.calibration_due} "
                    f"(needed by the step at {used_at})",
                )


@dataclass
class _PlanStep:
    """One instrument step as its kind's planner sees it (rig/kinds/base.py PlanStep)."""

    resolver: _Resolver
    doc: SourceDoc
    loc: Loc
    instrument: str
    config: InstrumentConfig
    state: InstrumentState | None

    @property
    def rig(self) -> RigConfig:
        return self.resolver.rig

    def error(self, message: str, *at: str | int) -> None:
        self.resolver.error(self.doc.mark((*self.loc, *at)), message)


def _short(text: str, n: int = 80) -> str:
    """A value as shown in a message: long ones are cut (a message must not carry a whole file)."""
    return text if len(text) <= n else text[: n - 3] + "..."


def _include_roots(path: Path, rig: RigConfig, rig_doc: SourceDoc | None) -> list[Path]:
    """The procedure's own folder, then the rig's include_path entries (relative to the rig file)."""
    base = rig_doc.path.parent if rig_doc is not None else Path.cwd()
    roots = [path.resolve().parent]
    for entry in rig.include_path:
        try:
            roots.append((base / entry).resolve())
        except (OSError, ValueError):  # pragma: no cover - a rig file naming an unusable folder
            continue
    return roots


def _display_path(target: Path) -> str:
    """How an included file is named in messages: relative to the working directory when possible."""
    try:
        return os.path.relpath(target)
    except ValueError:  # another drive on Windows
        return str(target)


def parse_overrides(pairs: list[str]) -> dict[str, tuple[Any, Mark, bool]]:
    """``--set k=v`` strings as overrides (marked as coming from the command line)."""
    out: dict[str, tuple[Any, Mark, bool]] = {}
    for n, pair in enumerate(pairs, start=1):
        key, sep, value = pair.partition("=")
        mark = Mark("--set", n, 1)
        if not sep or not key.strip():
            raise DiagnosticError([Diagnostic(mark, f"expected KEY=VALUE, got {pair!r}")])
        out[key.strip()] = (value.strip(), mark, True)
    return out


def _display_value(v: Any) -> str:
    if isinstance(v, list):
        return ",".join(_display_value(x) for x in v)
    return str(v)


def load_plan(
    path: str | Path,
    rig: RigConfig,
    *,
    rig_doc: SourceDoc | None = None,
    sensor: SensorSpec | None = None,
    overrides: dict[str, tuple[Any, Mark, bool]] | None = None,
    today: date | None = None,
) -> Plan:
    """Resolve the procedure at ``path`` into a Plan, or raise DiagnosticError with every problem."""
    path = Path(path)
    r = _Resolver(rig=rig, rig_doc=rig_doc, sensor=sensor, today=today or date.today())
    header = None
    try:
        r.roots = _include_roots(path, rig, rig_doc)
        header = r.resolve_file(path, overrides or {})
        r.check_references()
    except _Stop:
        pass
    except RecursionError:
        # the per-file limits bound each file's nesting; includes inside deep nesting can still add up
        r.diagnostics.append(Diagnostic(Mark(str(path), 1, 1), "the procedure nests too deeply to resolve "
                                        "(includes inside nested steps, many files deep); flatten it"))
    except (OSError, ValueError) as exc:
        r.diagnostics.append(Diagnostic(Mark(str(path), 1, 1), f"cannot read the procedure: {exc}"))
    if r.diagnostics or header is None:
        if not r.diagnostics:  # pragma: no cover - resolve_file always explains a None
            r.error(Mark(str(path), 1, 1), "procedure could not be loaded")
        raise DiagnosticError(r.diagnostics)
    params: dict[str, str] = {}
    doc_params = header.parameters
    ov = overrides or {}
    for name, spec in doc_params.items():
        raw = ov[name][0] if name in ov else spec.default
        try:
            params[name] = _display_value(convert_parameter(spec, raw, from_text=name in ov))
        except ValueError:  # pragma: no cover - already reported
            params[name] = str(raw)
    return Plan(
        procedure=header.procedure,
        title=header.title,
        revision=str(header.revision),
        source=str(path),
        rig=rig.name,
        sensor=sensor.serial if sensor else None,
        parameters=params,
        requires=list(header.requires),
        references=sorted(r.references_used),
        actions=r.actions,
    )


__all__ = ["load_plan", "parse_overrides"]
