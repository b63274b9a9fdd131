"""The plain actions of a procedure (``wait``, ``record``, ``prompt``, ``analyze``): arguments validated
and turned into plan actions with their durations."""

from __future__ import annotations

from typing import Any

from rig.kinds.base import fmt_s
from rig.names import name_problem
from rig.procedure.parameters import Parameters
from rig.procedure.plan import AnalyzeArgs, MountArgs, PromptArgs, RecordArgs, WaitArgs
from rig.procedure.schema import ANALYZE_COMMON, Analyze, Prompt, Record, Wait
from rig.yaml_source import Loc, SourceDoc

ANALYZE_SECONDS = 10.0


class PlainSteps(Parameters):
    """The plain actions of a resolution."""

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
        # the rig file names its instruments: what 'record' needs is one of kind imu, whatever its name
        imus = self.rig.names_of_kind("imu")
        if not any(n in requires for n in imus):
            wanted = f"'{imus[0]}'" if imus else f"an imu (rig '{self.rig.name}' has none)"
            self.error(doc.mark(loc, key=True), f"'record' needs the imu: add {wanted} to 'requires'")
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
            if args.mount.setup != "pier":  # on the pier no axis is under test: a dead one does not matter
                self.check_channel(doc, (*loc, "mount", "axis"), args.mount.axis)
            mount = MountArgs(**args.mount.model_dump())
        self.emit(doc, loc, "prompt", args=PromptArgs(message=args.message, choices=args.choices, mount=mount),
                  description=f"{args.message} [{'/'.join(args.choices)}]", resume=resume)

    def do_analyze(self, doc: SourceDoc, loc: Loc, body: Any, env: dict, requires: set, resume: str) -> None:
        body = self.substitute(doc, loc, body, env)
        args = self.validate_args(Analyze, doc, loc, body if isinstance(body, dict) else {"method": body})
        if not isinstance(args, Analyze):
            return
        # the method's own parameters, at their own keys
        params = self.validate_args(args.parameter_model(), doc, loc, args.model_extra)
        if params is None:
            return
        self.check_channel(doc, (*loc, "channel"), args.channel)
        for j, ch in enumerate(args.channels or []):
            self.check_channel(doc, (*loc, "channels", j), ch)
        desc = args.method + (f" {args.channel}" if args.channel else "") + (f" on {args.segments}" if args.segments else "")
        planned = AnalyzeArgs.of_step({k: getattr(args, k) for k in ANALYZE_COMMON}, params.model_dump())
        # a given name is checked by the schema; the one made of method, channel and segments here
        if args.name is None and args.method != "certificate" and (problem := name_problem(planned.result_name)):
            self.error(doc.mark((*loc, "segments") if args.segments else loc),
                       f"the result name made of method, channel and segments {problem}: give the step "
                       "a shorter 'name:'")
        self.emit(doc, loc, "analyze", args=planned, duration=ANALYZE_SECONDS, description=desc, resume=resume)
