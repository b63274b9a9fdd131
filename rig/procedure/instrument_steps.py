"""An instrument step (``table.step: ...``): checked against the rig, its arguments validated with its
kind's model, and planned by its kind (rig/kinds/), which keeps the instrument's expected state."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rig.config import InstrumentConfig, RigConfig
from rig.kinds.base import InstrumentState
from rig.kinds.registry import KINDS
from rig.procedure.parameters import Parameters
from rig.procedure.references import References
from rig.yaml_source import Loc, SourceDoc


class InstrumentSteps(Parameters, References):
    """Instrument steps, handed to their kind's planner."""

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
        for ref in spec.references_of(self.rig, cfg):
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


@dataclass
class _PlanStep:
    """One instrument step as its kind's planner sees it (rig/kinds/base.py PlanStep)."""

    resolver: InstrumentSteps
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
