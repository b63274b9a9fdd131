"""A run from start to end: run directory, journal, index row, rig connection, engine.

Used by ``rig run``, ``rig resume``, ``rig batch`` and the TUI. The run directory holds everything
needed to resume it (written and read through :class:`~rig.run_dir.RunDir`): ``procedure.yaml`` (the
resolved plan as run, and its JSON ``plan.json``), ``rig.yaml`` (the rig configuration used),
``run.json`` (sensor, speed, options) and the journal.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from drivers.clock import Clock, RealClock, VirtualClock
from drivers.link import LinkChange
from drivers.virtual_time import is_virtual
from rig.config import RigConfig, SensorInventory, SensorSpec, load_rig, load_sensors
from rig.engine import channel_pool, safe_state
from rig.engine.archive_files import archive_ends
from rig.engine.engine import Engine
from rig.engine.events import ActionEnd, Connected
from rig.engine.index_sync import IndexSync, with_repair
from rig.engine.instruments import open_rig
from rig.engine.journal import Journal, read_journal
from rig.engine.lab_link import open_run_index
from rig.engine.observer import RunObserver
from rig.engine.operator import Operator
from rig.engine.repair import repair_archive, repair_journal
from rig.engine.resume_point import ResumePoint, resume_point
from rig.engine.run_log import run_log
from rig.engine.runlock import RunLock
from rig.engine.runstore import INDEX_WAIT_S, new_run_id
from rig.engine.segment_windows import SegmentWindows
from rig.engine.services import NO_SERVICES, RunServices
from rig.engine.storage import NotEnoughSpace, Storage, restore_spilled, space_problem, spill_dir
from rig.names import inside
from rig.procedure.plan import AnalyzeArgs, Plan
from rig.run_dir import RunDir
from rig.store_url import store_url


@dataclass
class RunOutcome:
    """How a run ended."""

    run_id: str
    run_dir: Path
    status: str  # completed, aborted, failed, unsafe (the safe state could not be confirmed)
    message: str = ""  # the reason of any end but 'completed'
    aborted_by: str | None = None  # an aborted run: 'operator' or 'interlock'


def make_clock(rig: RigConfig, start: float | None = None) -> Clock:
    """The virtual clock of the running loop for a simulated rig, the real clock otherwise.

    A simulated run must run on a :class:`~drivers.virtual_time.VirtualTimeLoop` (``run_virtual``),
    whose own time is the simulated time; its speed cap is the loop's business, not the clock's.
    """
    if rig.simulated:
        if not is_virtual():
            raise RuntimeError("a simulated rig runs on a virtual-time loop (drivers.virtual_time.run_virtual)")
        return VirtualClock(start=start)
    return RealClock()


async def _execute(
    *,
    plan: Plan,
    rig: RigConfig,
    inventory: SensorInventory,
    sensor: SensorSpec,
    clock: Clock,
    run_id: str,
    run_dir: Path,
    sync: IndexSync,
    operator: Operator,
    observers: Sequence[RunObserver],
    start_after: int,
    unattended: bool,
    on_engine: Callable[[Engine], None] | None = None,
    seed: int = 0,
    constants_seed: int | None = None,
    reopen: Sequence[str] = (),
    lead_in: float = 0.0,
    services: RunServices = NO_SERVICES,
) -> RunOutcome:
    from rig.engine.analysis_steps import NOISE_METHODS, make_runner

    storage = Storage(run_dir, run_id)
    storage.make_reserve()
    journal = Journal(RunDir(run_dir).journal_file, clock, fsync=rig.recording.fsync, observers=observers,
                      storage=storage)
    needed = sorted({a.instrument for a in plan.actions if a.instrument} | set(plan.requires))
    status, message, aborted_by = "failed", "", None
    engine: Engine | None = None
    ended = False  # run_end written: every run that started ends with one, whatever ended it
    decided = False  # the engine said how the run ended
    stop_links: Callable[[], None] | None = None  # the link watch, once the rig is connected
    try:
        try:
            conn = await open_rig(rig, clock, needed, inventory=inventory, sensor=sensor, seed=seed,
                                  constants_seed=constants_seed, simulators=services.simulators)
        except asyncio.CancelledError as exc:
            # SIGTERM or Ctrl-C while connecting: the run is over, and says so like any other end
            if (task := asyncio.current_task()) is not None:
                task.uncancel()  # taken: the run ends here, the caller gets its outcome
            status, aborted_by = "aborted", "operator"
            message = f"{_interruption(exc)} while connecting the rig"
            journal.write("abort", reason=message, by=aborted_by)
            return RunOutcome(run_id, run_dir, status, message, aborted_by)
        except Exception as exc:
            message = f"could not connect the rig: {exc}"  # the finally below stores it in the index
            journal.write("error", message=message)
            return RunOutcome(run_id, run_dir, "failed", message)
        journal.write("connected", instruments={n: conn.urls[n] for n in needed})
        stop_links = conn.on_link_change(lambda change: _journal_link(journal, change))
        if any(a.kind == "analyze" and isinstance(a.args, AnalyzeArgs) and a.args.method in NOISE_METHODS
               for a in plan.actions):
            channel_pool.warm_up()  # the analysis workers start on the other core while the rig records
        try:
            engine = Engine(plan=plan, rig=rig, conn=conn, clock=clock, run_dir=run_dir, journal=journal,
                            operator=operator, sensor=sensor,
                            analysis=make_runner(rig=rig, inventory=inventory, sensor=sensor, sync=sync,
                                                 run_id=run_id, certify=services.certify),
                            start_after=start_after, unattended=unattended, storage=storage,
                            reopen=reopen, lead_in=lead_in)
            if on_engine is not None:
                on_engine(engine)
            status = await engine.run()
            decided = True
            # an unconfirmed heater-off is retried for a while more, the run's last duty before the links close
            status = await engine.finish_retrying(safe_state.UNSAFE_GRACE_S)
            message = engine.error
            aborted_by = engine.aborted_by if status == "aborted" else None
            if storage.failure is not None and storage.failure not in message:
                message = f"{message}; {storage.failure}" if message else storage.failure
            # the rig is already in its safe state and the data are written: the run is over even
            # if closing a link below were to hang
            stop_links()
            stop_links = None
            journal.write("run_end", status=status, message=message)
            ended = True
        finally:
            if engine is not None:  # whatever ended the run, no retry outlives the links
                await engine.finish_retrying(0.0)
            try:
                async with asyncio.timeout(15.0):
                    await conn.close()
            except TimeoutError:
                journal.write("error", message="closing the instrument links timed out")
    except BaseException as exc:
        if not ended and not decided:  # what ended the run before its engine could say
            if isinstance(exc, asyncio.CancelledError | KeyboardInterrupt):
                status, message = "aborted", message or _interruption(exc)
            else:
                message = message or f"{type(exc).__name__}: {exc}"
        raise
    finally:
        if stop_links is not None:
            stop_links()
        if not ended:
            journal.write("run_end", status=status, message=message)
        ended_at = datetime.now(UTC)
        # what the index refused during the run is written from the run directory now, while the
        # journal can still say whether that worked
        sync.catch_up(journal, status=status, ended=ended_at.isoformat(), message=message)
        journal.close()
        if storage.failure is not None:
            message = _storage_report(message, engine, journal, storage)
        storage.close()
        refused = sync.behind or sync.attempt(
            lambda: sync.index.set_status(run_id, status, ended=ended_at, message=message))
        if refused is not None:  # the run directory stays the record
            message = "; ".join(m for m in (message, f"the run index was not updated: {with_repair(refused)}") if m)
    return RunOutcome(run_id, run_dir, status, message, aborted_by)


def _interruption(exc: BaseException) -> str:
    """What interrupted the run: a signal handler cancels with the signal's name (rig.cli_run), the
    asyncio runner's Ctrl-C without one."""
    return f"interrupted by {exc.args[0]}" if exc.args else "interrupted (Ctrl-C)"


def _journal_link(journal: Journal, change: LinkChange) -> None:
    if change.up:
        journal.write("link_restored", instrument=change.instrument, outage_s=change.down_s)
    else:
        journal.write("link_lost", instrument=change.instrument, reason=change.reason)


def _storage_report(message: str, engine: Engine | None, journal: Journal, storage: Storage) -> str:
    """The end message of a run its disk failed: the failure, how the rig was left, and where what
    could not be written went (``rig resume`` puts it back)."""
    parts = [message or storage.failure or ""]
    if engine is not None and engine.safe_summary:
        parts.append(engine.safe_summary)
    kept = []
    if journal.file.spilled is not None:
        kept.append(f"{journal.file.spilled[1]} journal event(s)")
    if engine is not None and engine.recorder is not None and engine.recorder.spilled is not None:
        kept.append("the last samples")
    if kept:
        parts.append(" and ".join(kept) + f" kept in {storage.spill} (rig resume writes them back)")
    if journal.file.lost:
        parts.append(f"{journal.file.lost} journal event(s) could not be written anywhere")
    return "; ".join(p for p in parts if p)


async def start_run(
    plan: Plan,
    *,
    rig_path: Path,
    sensors_path: Path,
    sensor_serial: str,
    runs_dir: Path,
    operator: Operator,
    speed: float | None = None,
    observers: Sequence[RunObserver] = (),
    on_started: Callable[[str, Path], None] | None = None,
    on_engine: Callable[[Engine], None] | None = None,
    unattended: bool = False,
    seed: int = 0,
    start_time: float | None = None,
    index_wait: float = INDEX_WAIT_S,
    services: RunServices = NO_SERVICES,
) -> RunOutcome:
    """Create the run directory and execute ``plan``.

    ``observers`` (the progress display, the TUI: :class:`~rig.engine.observer.RunObserver`) receive
    every journal event and progress report of the run. ``speed`` is recorded in ``run.json`` (the cap a simulated run ran at; the caller's loop
    applies it). ``start_time`` (UNIX seconds) sets a simulated run's clock, for runs that must
    repeat to the bit; default the wall time. ``index_wait``: how long an index write waits for
    another process's lock before the run goes on without it (seconds). ``services``: what a simulated
    rig or a certificate step needs from above the engine (:mod:`rig.sessions` hands them in).
    """
    rig = load_rig(rig_path)
    inventory = load_sensors(sensors_path)
    sensor = inventory.get(sensor_serial)
    clock = make_clock(rig, start=start_time)
    runs_dir.mkdir(parents=True, exist_ok=True)
    if (problem := space_problem(runs_dir, rig)) is not None:
        raise NotEnoughSpace(problem)
    started = clock.utcnow()
    while True:  # mkdir claims the id atomically: two runs started in the same second get two directories
        run_id = new_run_id(runs_dir, plan.procedure, sensor.serial, started)
        run_dir = inside(runs_dir, run_id, "run id")
        try:
            run_dir.mkdir()
            break
        except FileExistsError:
            continue
    with RunLock(run_dir, "run"):
        return await _start_locked(plan, run_id=run_id, run_dir=run_dir, rig=rig, rig_path=rig_path,
                                   sensors_path=sensors_path, inventory=inventory, sensor=sensor, clock=clock,
                                   runs_dir=runs_dir, operator=operator, speed=speed, observers=observers,
                                   on_started=on_started, on_engine=on_engine, unattended=unattended, seed=seed,
                                   started=started, index_wait=index_wait, services=services)


async def _start_locked(
    plan: Plan,
    *,
    run_id: str,
    run_dir: Path,
    rig: RigConfig,
    rig_path: Path,
    sensors_path: Path,
    inventory: SensorInventory,
    sensor: SensorSpec,
    clock: Clock,
    runs_dir: Path,
    operator: Operator,
    speed: float | None,
    observers: Sequence[RunObserver],
    on_started: Callable[[str, Path], None] | None,
    on_engine: Callable[[Engine], None] | None,
    unattended: bool,
    seed: int,
    started: datetime,
    index_wait: float,
    services: RunServices,
) -> RunOutcome:
    run = RunDir(run_dir)
    run.create()
    run.write_plan(plan)
    run.copy_configuration(rig_path, sensors_path)
    run.write_meta(run_id=run_id, sensor=sensor.serial, speed=speed, rig_file=str(rig_path),
                   procedure_file=plan.source, parameters=plan.parameters, seed=seed)
    sync = IndexSync(open_run_index(runs_dir, timeout=index_wait, lab_url=store_url(rig.history)), run_id, run_dir)
    refused = sync.attempt(lambda: sync.index.add_run(
        run_id, procedure=plan.procedure, sensor=sensor.serial, rig=rig.name, simulated=rig.simulated,
        started=started, directory=run_dir))
    if on_started is not None:
        on_started(run_id, run_dir)
    journal = Journal(run.journal_file, clock, fsync=rig.recording.fsync, observers=observers)
    journal.write("run_start", run_id=run_id, procedure=plan.procedure, sensor=sensor.serial, rig=rig.name,
                  simulated=rig.simulated, speed=speed, parameters=plan.parameters, actions=plan.last_index)
    sync.report(journal, "run", refused)
    journal.close()
    with run_log(run.log_file):
        return await _execute(plan=plan, rig=rig, inventory=inventory, sensor=sensor, clock=clock, run_id=run_id,
                              run_dir=run_dir, sync=sync, operator=operator, observers=observers,
                              start_after=0, unattended=unattended, on_engine=on_engine, seed=seed,
                              services=services)


def last_completed(run_dir: Path) -> tuple[int, float, list[str]]:
    """From a journal: the last completed action index, the last timestamp, and open segment labels."""
    done, last_ts = 0, 0.0
    windows = SegmentWindows()
    for ev in read_journal(run_dir):
        last_ts = max(last_ts, ev.ts)
        windows.feed(ev)
        if isinstance(ev, ActionEnd):
            done = max(done, ev.index)
    return done, last_ts, list(windows.open)


def _recorded(events: Sequence[Any], rig: RigConfig) -> bool:
    """Did the dead process record the IMU (it connected one)?"""
    connected = [e for e in events if isinstance(e, Connected)]
    imus = set(rig.names_of_kind("imu"))
    return bool(connected) and bool(imus & set(connected[-1].instruments))


async def resume_run(
    run_dir: Path,
    *,
    operator: Operator,
    speed: float | None = None,
    observers: Sequence[RunObserver] = (),
    on_engine: Callable[[Engine], None] | None = None,
    unattended: bool = False,
    index_wait: float = INDEX_WAIT_S,
    services: RunServices = NO_SERVICES,
) -> RunOutcome:
    """Continue a run whose process died, on the rig it recorded: from its first step whose data did
    not all reach the disk (:mod:`rig.engine.resume_point`), after its last completed step at the latest.

    Raises :class:`RunLocked` if another process still holds the run.
    """
    with RunLock(run_dir, "resume"):
        return await _resume_locked(run_dir, operator=operator, speed=speed, observers=observers,
                                    on_engine=on_engine, unattended=unattended, index_wait=index_wait,
                                    services=services)


async def _resume_locked(
    run_dir: Path,
    *,
    operator: Operator,
    speed: float | None,
    observers: Sequence[RunObserver],
    on_engine: Callable[[Engine], None] | None,
    unattended: bool,
    index_wait: float,
    services: RunServices,
) -> RunOutcome:
    run = RunDir(run_dir)
    meta = run.meta()
    run_id = meta.run_id
    rig = run.rig()
    if (problem := space_problem(run_dir.parent, rig)) is not None:
        raise NotEnoughSpace(problem)
    inventory = run.sensors()
    sensor = inventory.get(meta.sensor)
    plan = run.plan()
    # what a full disk kept outside the run goes back first (it may complete the journal's torn last
    # line); then torn tails: what gets appended next must start on a whole line and a whole record
    restored = restore_spilled(run_dir, run_id)
    repairs = [r for r in [repair_journal(run.journal_file)] if r is not None]
    done, last_ts, _ = last_completed(run_dir)
    if plan.next_after(done) is None:
        return RunOutcome(run_id, run_dir, "completed", "nothing left to run")
    repairs += repair_archive(run.data_dir, run_dir)
    events = list(read_journal(run_dir))
    point = resume_point(plan, events, archive_ends(run.data_dir), records=_recorded(events, rig))
    assert point is not None  # an action is left (above)
    # simulated time must continue after what the crashed run already recorded
    clock = make_clock(rig, start=max(last_ts + 1.0, datetime.now(UTC).timestamp()) if rig.simulated else None)
    # the process that died may have left the index behind the directory: rewritten at the end
    sync = IndexSync(open_run_index(run_dir.parent, timeout=index_wait, lab_url=store_url(rig.history)), run_id,
                     run_dir, rewrite=True)

    def running() -> None:
        if sync.index.run(run_id) is None:
            sync.index.add_run(run_id, procedure=plan.procedure, sensor=sensor.serial, rig=rig.name,
                               simulated=rig.simulated, started=clock.utcnow(), directory=run_dir)
        sync.index.set_status(run_id, "running")

    refused = sync.attempt(running)
    journal = Journal(run.journal_file, clock, fsync=rig.recording.fsync, observers=observers)
    sync.report(journal, "status", refused)
    if restored is not None:
        journal.write("repair", what="spill_restored", file=str(spill_dir(run_id)),
                      action="appended what the disk had refused", **restored)
    for r in repairs:
        journal.write("repair", **r)
    _journal_resume(journal, point, speed)
    journal.close()
    with run_log(run.log_file):
        return await _execute(plan=plan, rig=rig, inventory=inventory, sensor=sensor, clock=clock, run_id=run_id,
                              run_dir=run_dir, sync=sync, operator=operator, observers=observers,
                              start_after=point.after, unattended=unattended, on_engine=on_engine,
                              # new noise, the same rig and unit (a crash does not change them)
                              seed=meta.seed + 1, constants_seed=meta.seed,
                              # opened again once the rig is restored: its movements lie outside them
                              reopen=point.reopen, lead_in=point.lead_in, services=services)


def _journal_resume(journal: Journal, point: ResumePoint, speed: float | None) -> None:
    """The windows the crash left: those still open end where their data do, those reaching past the
    restart are cut back (or dropped); then the resume itself."""
    for cut in reversed(point.cuts):
        if cut.open and not cut.dropped:
            journal.write("segment_end", label=cut.label, ts=cut.until, closed_by="resume")
        else:
            journal.write("segment_cut", label=cut.label, start=cut.start, until=cut.until)
    journal.write("resume", after_index=point.after, crashed_at=point.crashed_at, speed=speed,
                  reopened_segments=point.reopened, completed_index=point.completed, data_end=point.data_end,
                  void_from=point.void_from, redone=point.redone, missing=point.missing,
                  missing_reason=point.missing_reason, lead_in_s=point.lead_in)
