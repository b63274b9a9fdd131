"""Procedure parameters: their values (defaults, ``--set`` and an include's ``with:``, converted to
their declared types) and the substitution of ``{name}`` references in step bodies."""

from __future__ import annotations

import re
from typing import Any

from rig.procedure.resolution import Resolution, Skip, short
from rig.procedure.schema import ParameterSpec, convert_parameter
from rig.procedure.template import TemplateError, fill_template, template_fields
from rig.yaml_source import Diagnostic, DiagnosticError, Loc, Mark, SourceDoc


class _Invalid:
    """The value of a parameter that already failed; steps using it are skipped, not reported again."""


INVALID = _Invalid()
_WHOLE_REF = re.compile(r"^\{(\w+)\}$")


class Parameters(Resolution):
    """Binding a file's parameters and filling them into its steps."""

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
                raise Skip
            if env[name] is INVALID:
                raise Skip
            return env[name]
        try:
            names = template_fields(value)
        except TemplateError as exc:
            self.error(doc.mark(loc), f"cannot fill in '{short(value)}': {exc}")
            raise Skip from None
        for name in names:
            if env.get(name) is INVALID:
                raise Skip
            if name not in env:
                self.error(doc.mark(loc), f"unknown parameter '{name}' in '{short(value)}' "
                           f"(known: {', '.join(sorted(env))})")
                raise Skip
        try:
            return fill_template(value, env, max_width=self.limits.max_label_width,
                                 max_length=self.limits.max_text_length)
        except TemplateError as exc:
            self.error(doc.mark(loc), f"cannot fill in '{short(value)}': {exc}")
            raise Skip from None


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


def display_value(v: Any) -> str:
    if isinstance(v, list):
        return ",".join(display_value(x) for x in v)
    return str(v)
