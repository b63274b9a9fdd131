"""``rig run``, ``rig resume`` and ``rig batch``: execute procedures on the rig."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
from collections.abc import Coroutine
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rig.cli_types import seed_number, speed_factor
from rig.cli_validate import add_plan_arguments, print_diagnostics, resolve_plan
from rig.diagnostics import Diagnostic, DiagnosticError, Mark, option_mark
from rig.paths import DEFAULT_RIG, DEFAULT_SENSORS, DEFAULT_SIM_RIG

if TYPE_CHECKING:
    from rig.engine.engine import Engine
    from rig.engine.operator import Operator
    from rig.engine.session import RunOutcome
    from rig.procedure.plan import Plan

# the models (pydantic) and the engine (numpy, ObsPy, the drivers) are imported by the commands that
# run something, so that the parser, and every other command, starts without them

# the exit status of a run by how it ended (README "Exit codes"); 2 is "invalid": refused before anything ran
EXIT = {"completed": 0, "failed": 1, "invalid": 2, "interlock": 3, "unsafe": 4, "aborted": 130}


def exit_code(outcome: RunOutcome) -> int:
    """0 completed, 1 failed, 3 aborted by an interlock, 4 unsafe, 130 aborted by the operator (Ctrl-C...)."""
    if outcome.status == "aborted" and outcome.aborted_by == "interlock":
        return EXIT["interlock"]
    return EXIT.get(outcome.status, 1)


def end_reason(outcome: RunOutcome) -> str:
    """One line saying how a run ended and why, for the terminal and the batch table."""
    if outcome.status == "completed":
        return f"completed: {outcome.message}" if outcome.message else "completed"
    return f"{outcome.status}: {outcome.message or 'no reason recorded (see journal.jsonl)'}"


def _prompts(plan: Plan, after: int = 0) -> list[tuple[str, list[str]]]:
    from rig.procedure.plan import PromptArgs

    return [(a.args.message, list(a.args.choices)) for a in plan.actions
            if isinstance(a.args, PromptArgs) and a.index > after]


def _operator(args: argparse.Namespace, prompts: list[tuple[str, list[str]]] | None = None, *,
              answers: Path | None = None, strict: bool = True) -> Operator:
    """Who answers the prompts; an answers file is checked against ``prompts`` here, before anything runs."""
    from rig.engine.operator import ScriptedOperator, TerminalOperator

    prompts = prompts or []
    answers = answers or getattr(args, "answers", None)
    if answers:
        return ScriptedOperator.from_file(answers, default_first=bool(args.yes), prompts=prompts, strict=strict)
    if getattr(args, "yes", False):
        return ScriptedOperator(default_first=True)
    if prompts and not sys.stdin.isatty():
        # nobody could answer: refuse before anything moves rather than guess
        n = len(prompts)
        raise DiagnosticError([Diagnostic(option_mark("--yes"), f"the procedure asks the operator {n} "
                                          f"time{'s' if n != 1 else ''} and stdin is not a terminal: "
                                          "give --yes or --answers FILE")])
    return TerminalOperator()


def _sensor_error(sensor: str | None, sensors: Path) -> Diagnostic | None:
    from rig.config import load_sensors

    if sensor:
        return None  # an unknown serial is reported by resolve_plan
    try:
        known = ", ".join(s.serial for s in load_sensors(sensors).sensors)
    except DiagnosticError:
        known = f"see {sensors}"
    return Diagnostic(option_mark("--sensor"), f"a run needs the serial of the unit on the rig (known: {known})")


def _runs_dir_error(runs_dir: Path, rig_path: Path) -> Diagnostic | None:
    from rig.config import load_rig
    from rig.engine.runstore import IndexBusy, RunIndex
    from rig.engine.session import space_problem

    try:
        runs_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return Diagnostic(option_mark("--runs-dir"), f"cannot create {runs_dir}: {exc.strerror or exc}")
    if not os.access(runs_dir, os.W_OK | os.X_OK):
        return Diagnostic(option_mark("--runs-dir"), f"{runs_dir} is not writable")
    if (problem := space_problem(runs_dir, load_rig(rig_path))) is not None:
        return Diagnostic(option_mark("--runs-dir"), problem)
    # a damaged index is refused before the run directory is made (rig.cli says so in one line); a
    # locked one is no reason not to run (the run's writes wait for it, or catch up at its end)
    with contextlib.suppress(IndexBusy):
        RunIndex(runs_dir / "index.sqlite", timeout=0.0).check()
    return None


def _install_signals(engine: Engine) -> None:
    # SIGUSR1 pauses and SIGUSR2 continues a running procedure (Ctrl-C aborts it safely).
    import asyncio

    loop = asyncio.get_running_loop()
    try:
        loop.add_signal_handler(signal.SIGUSR1, engine.request_pause, "SIGUSR1")
        loop.add_signal_handler(signal.SIGUSR2, engine.request_resume)
        loop.add_signal_handler(signal.SIGTERM, engine.request_abort, "SIGTERM")
    except (NotImplementedError, RuntimeError):  # pragma: no cover - not on this platform
        pass


def _report(outcome: RunOutcome) -> int:
    from rig.run_summary import print_summary

    if outcome.status != "completed" or outcome.message:
        print(f"run {outcome.run_id} {end_reason(outcome)}", file=sys.stderr)
    print_summary(outcome.run_dir)  # results with U and verdicts, time, trips, deviations; then the paths
    return exit_code(outcome)


def _run_on_loop(main: Coroutine[Any, Any, RunOutcome], *, simulated: bool, speed: float | None) -> RunOutcome:
    """A simulated rig runs on virtual time (capped at ``speed`` x real time if given), a real one
    on a plain asyncio loop."""
    import asyncio

    from drivers.virtual_time import run_virtual

    if simulated:
        return run_virtual(_terminable(main), speed=speed)
    return asyncio.run(_terminable(main))


async def _terminable(main: Coroutine[Any, Any, RunOutcome]) -> RunOutcome:
    """``main``, which a SIGTERM cancels until the engine takes the signal over (``_install_signals``):
    Python's default would end the process at once, the run's index row left 'running'. The session
    ends a run cancelled while it connects the rig as 'aborted', with its run_end."""
    import asyncio

    task = asyncio.current_task()
    if task is not None:
        with contextlib.suppress(NotImplementedError, RuntimeError):  # not on this platform
            asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, task.cancel, "SIGTERM")
    return await main


def _speed_error(speed: float | None, simulated: bool, where: str) -> Diagnostic | None:
    if speed is not None and not simulated:
        return Diagnostic(option_mark(where), "only applies to a simulated rig (--sim)")
    return None


def _rig_path(args: argparse.Namespace) -> Path:
    if args.sim and args.rig is None:
        return DEFAULT_SIM_RIG
    return args.rig or DEFAULT_RIG


def cmd_run(args: argparse.Namespace) -> int:
    """Validate, then execute a procedure; prints the run directory."""
    from rig.engine.operator import ScriptedOperator
    from rig.engine.progress import ProgressPrinter
    from rig.sessions import start_run

    rig_path = _rig_path(args)
    try:
        plan, simulated, operator = _prepare(args, rig_path)
        if (err := _runs_dir_error(args.runs_dir, rig_path)) is not None:
            raise DiagnosticError([err])
    except DiagnosticError as exc:
        print_diagnostics(exc)
        return 2
    printer = ProgressPrinter()

    def started(run_id: str, run_dir: Path) -> None:
        print(f"run {run_id} in {run_dir}", file=sys.stderr)

    try:
        outcome = _run_on_loop(start_run(
            plan, rig_path=rig_path, sensors_path=args.sensors, sensor_serial=args.sensor,
            runs_dir=args.runs_dir, operator=operator, speed=args.speed, observers=[printer],
            on_started=started, on_engine=_install_signals, unattended=isinstance(operator, ScriptedOperator),
            seed=args.seed,
        ), simulated=simulated, speed=args.speed)
    except KeyboardInterrupt:
        printer.done()
        print("aborted (Ctrl-C); the rig was left in a safe state", file=sys.stderr)
        return 130
    printer.done()
    return _report(outcome)


def _prepare(args: argparse.Namespace, rig_path: Path, answers: Path | None = None,
             strict: bool = True) -> tuple[Plan, bool, Operator]:
    """Everything checked before a run starts: plan, sensor, rig, --speed, prompts and answers
    (``strict``: every answer must be taken by a prompt of this plan)."""
    from rig.config import load_rig

    errors = [e for e in [_sensor_error(args.sensor, args.sensors)] if e is not None]
    try:
        plan, _ = resolve_plan(args, rig_path)
    except DiagnosticError as exc:
        raise DiagnosticError([*errors, *exc.diagnostics]) from None
    simulated = load_rig(rig_path).simulated
    if args.sim and not simulated:
        errors.append(Diagnostic(Mark(str(rig_path), 1, 1), "--sim needs a simulated rig file (simulated: true)"))
    if (err := _speed_error(args.speed, simulated, "--speed")) is not None:
        errors.append(err)
    try:
        operator = _operator(args, _prompts(plan), answers=answers, strict=strict)
    except DiagnosticError as exc:
        errors.extend(exc.diagnostics)
    if errors:
        raise DiagnosticError(errors)
    return plan, simulated, operator


def _find_run(run: str, runs_dir: Path) -> Path:
    p = Path(run)
    if (p / "run.json").is_file():
        return p
    if (runs_dir / run / "run.json").is_file():
        return runs_dir / run
    raise FileNotFoundError(f"no run '{run}' (not a run directory, nor a run id in {runs_dir})")


def cmd_resume(args: argparse.Namespace) -> int:
    """Continue a run whose process died, from its first step whose data did not reach the disk."""
    from rig.config import load_rig
    from rig.engine.operator import ScriptedOperator
    from rig.engine.progress import ProgressPrinter
    from rig.engine.runlock import RunLock, RunLocked
    from rig.engine.session import last_completed
    from rig.run_files import check_resumable
    from rig.sessions import resume_run

    try:
        run_dir = _find_run(args.run, args.runs_dir)
        with RunLock(run_dir, "resume"):  # a run another process owns is refused as that, first
            pass
        plan = check_resumable(run_dir).plan
        if (err := _runs_dir_error(run_dir.parent, run_dir / "rig.yaml")) is not None:
            raise DiagnosticError([err])
        done = last_completed(run_dir)[0]
        if plan.next_after(done) is None:
            print(f"run {run_dir.name} had already completed all {plan.last_index} steps: nothing to resume",
                  file=sys.stderr)
            print(run_dir)
            return 0
        # answers are checked against the prompts still to come (those before the crash are answered)
        operator = _operator(args, _prompts(plan, after=done), strict=False)
        simulated = load_rig(run_dir / "rig.yaml").simulated
        if (err := _speed_error(args.speed, simulated, "--speed")) is not None:
            raise DiagnosticError([err])
    except DiagnosticError as exc:
        print_diagnostics(exc)
        return 2
    except FileNotFoundError as exc:
        print(f"rig resume: error: {exc}", file=sys.stderr)
        return 2
    except RunLocked as exc:
        print(f"rig resume: error: {exc}", file=sys.stderr)
        return 2
    printer = ProgressPrinter()
    try:
        outcome = _run_on_loop(resume_run(run_dir, operator=operator, speed=args.speed, observers=[printer],
                                          on_engine=_install_signals,
                                          unattended=isinstance(operator, ScriptedOperator)),
                               simulated=simulated, speed=args.speed)
    except KeyboardInterrupt:
        printer.done()
        return 130
    except RunLocked as exc:  # another process owns the run: refuse before touching anything
        printer.done()
        print(f"rig resume: error: {exc}", file=sys.stderr)
        return 2
    printer.done()
    return _report(outcome)


def cmd_batch(args: argparse.Namespace) -> int:
    """Check every entry, then run them one after another; summary table; non-zero if any did not complete."""
    from rig.batch_file import load_batch
    from rig.engine.operator import ScriptedOperator
    from rig.engine.progress import ProgressPrinter
    from rig.sessions import start_run

    try:
        entries = load_batch(args.file)
    except DiagnosticError as exc:
        print_diagnostics(exc)
        return 2
    # (entry, its options, rig file, plan, simulated, operator, why invalid): plan and operator None when invalid
    prepared: list[tuple[dict[str, Any], argparse.Namespace, Path, Plan | None, bool, Operator | None, str]] = []
    invalid = 0
    for e in entries:
        ns = argparse.Namespace(procedure=e["procedure"], sensors=args.sensors, sensor=e["sensor"],
                                overrides=e["set"], rig=e["rig"] or args.rig, sim=args.sim,
                                speed=e["speed"] or args.speed, yes=args.yes, answers=args.answers)
        rig_path = _rig_path(ns)
        try:
            # the batch's --answers serves every entry: an answer for another entry's prompt is no error
            plan, simulated, operator = _prepare(ns, rig_path, answers=e["answers"], strict=e["answers"] is not None)
            prepared.append((e, ns, rig_path, plan, simulated, operator, ""))
        except DiagnosticError as exc:
            invalid += 1
            print(f"== {e['mark']}: {Path(e['procedure']).name} {e['sensor']}: invalid", file=sys.stderr)
            print_diagnostics(exc)
            n = len(exc.diagnostics)
            prepared.append((e, ns, rig_path, None, False, None, f"invalid: {n} error{'s' if n != 1 else ''}"))
    if invalid == 0 and (err := next((d for x in prepared if (d := _runs_dir_error(args.runs_dir, x[2]))), None)):
        print(err, file=sys.stderr)
        return 2
    if invalid:
        # refuse the whole batch before anything moves: a batch is left unattended, and half a batch is worse
        _batch_table([(Path(x[0]["procedure"]).name, x[0]["sensor"], x[6] or "valid, not run") for x in prepared])
        print(f"{invalid} of {len(prepared)} batch entries invalid; nothing was run", file=sys.stderr)
        return 2
    rows: list[tuple[str, str, str]] = []
    codes: list[int] = []
    for e, ns, rig_path, entry_plan, simulated, entry_operator, _ in prepared:
        assert entry_plan is not None and entry_operator is not None  # an invalid entry refused the batch above
        if EXIT["aborted"] in codes:  # the operator stopped the batch, not only this run
            rows.append((Path(e["procedure"]).name, e["sensor"], "not run (the batch was aborted)"))
            continue
        print(f"== {Path(e['procedure']).name} {e['sensor']}", file=sys.stderr)
        printer = ProgressPrinter()
        try:
            outcome = _run_on_loop(start_run(
                entry_plan, rig_path=rig_path, sensors_path=args.sensors, sensor_serial=e["sensor"],
                runs_dir=args.runs_dir, operator=entry_operator, speed=ns.speed, observers=[printer],
                on_engine=_install_signals, unattended=isinstance(entry_operator, ScriptedOperator),
            ), simulated=simulated, speed=ns.speed)
        except KeyboardInterrupt:
            printer.done()
            print("batch interrupted (Ctrl-C); the rig was left in a safe state", file=sys.stderr)
            return 130
        printer.done()
        if outcome.status != "completed":
            print(f"run {outcome.run_id} {end_reason(outcome)}", file=sys.stderr)
        rows.append((Path(e["procedure"]).name, e["sensor"], f"{end_reason(outcome)}  ({outcome.run_dir})"))
        codes.append(exit_code(outcome))
    _batch_table(rows)
    # the most serious end of any run: unsafe, then aborted by the operator, by an interlock, failed
    return next((c for c in (EXIT["unsafe"], EXIT["aborted"], EXIT["interlock"], EXIT["failed"]) if c in codes), 0)


def _batch_table(rows: list[tuple[str, str, str]]) -> None:
    width = max(len("procedure"), *(len(r[0]) for r in rows))
    print(f"{'procedure':<{width}}  sensor  status")
    for proc, sensor, status in rows:
        print(f"{proc:<{width}}  {sensor:<6}  {status}")


def _prompt_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--answers", type=Path, metavar="FILE",
                   help="YAML file answering the prompts: a list in prompt order, or a mapping of prompt text "
                        "to answer (checked against the procedure before anything runs)")
    p.add_argument("--yes", action="store_true",
                   help="answer every prompt (not answered by --answers) with its first choice")


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--speed", type=speed_factor, default=None,
                   help="cap a simulated run at this many times real time (default: as fast as the machine allows)")
    p.add_argument("--runs-dir", type=Path, default=Path("runs"), help="where runs are stored (default runs/)")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``rig run``, ``rig resume`` and ``rig batch``."""
    p = sub.add_parser("run", help="validate and execute a procedure on the rig")
    add_plan_arguments(p, rig_default=None,
                       rig_help="rig configuration (default config/rig.yaml; with --sim config/rig.sim.yaml)")
    p.add_argument("--sim", action="store_true", help="run on the built-in simulated rig (config/rig.sim.yaml)")
    _common(p)
    _prompt_options(p)
    p.add_argument("--seed", type=seed_number, default=0, help="random seed of the simulated rig (default 0)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("resume", help="continue a run whose process died, from its first step whose data did "
                                      "not reach the disk")
    p.add_argument("run", help="run directory, or run id with --runs-dir")
    _common(p)
    _prompt_options(p)
    p.set_defaults(func=cmd_resume)

    p = sub.add_parser("batch", help="check every entry of a YAML list of runs, then run them one after another")
    p.add_argument("file", type=Path, help="batch file: a list of {procedure, sensor, set, rig, speed, answers}")
    p.add_argument("--rig", type=Path, default=None,
                   help="rig configuration of entries that name none (default config/rig.yaml; "
                        "with --sim config/rig.sim.yaml)")
    p.add_argument("--sim", action="store_true", help="run on the built-in simulated rig (config/rig.sim.yaml)")
    p.add_argument("--sensors", type=Path, default=DEFAULT_SENSORS,
                   help="sensor inventory (default config/sensors.yaml)")
    _common(p)
    _prompt_options(p)
    p.set_defaults(func=cmd_batch)
