"""What runs beside the procedure for the whole run: the recorder (IMU frames to the archive), the
readings (every temperature-reading instrument into the journal at the configured interval) and the
interlocks (judged every clock second, and what a trip does)."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drivers.base import InstrumentError, InstrumentLinkLost
from rig.engine import interlocks
from rig.engine.storage import StorageFailure, free_bytes
from rig.kinds.registry import KINDS

if TYPE_CHECKING:
    from drivers.clock import Clock
    from rig.config import RigConfig
    from rig.engine.engine_state import EngineState
    from rig.engine.instruments import RigConnection
    from rig.engine.journal import Journal
    from rig.engine.recorder import Recorder
    from rig.engine.run_control import RunControl
    from rig.engine.safe_state import SafeStates


class Watchers:
    """The run's background tasks: they write what they see into the run's state, ask the run control
    to pause or abort, and bring the rig to its safe state on a trip through the safe states."""

    #: clock seconds between looks at the free disk space (a statvfs call; the disk fills in hours)
    DISK_CHECK_S = 10.0

    def __init__(self, state: EngineState, *, rig: RigConfig, run_dir: Path, clock: Clock, conn: RigConnection,
                 journal: Journal, recorder: Recorder | None, control: RunControl, safe: SafeStates,
                 unattended: bool) -> None:
        self.state, self.rig, self.run_dir, self.clock, self.conn = state, rig, run_dir, clock, conn
        self.journal, self.recorder, self.control, self.safe = journal, recorder, control, safe
        self.unattended = unattended

    @property
    def conditions(self) -> interlocks.Conditions:
        """The latest readings the interlocks judge (in the run's state)."""
        return self.state.conditions

    def start(self) -> None:
        """Start the recorder, the readings and the interlocks (their tasks go into the run's state)."""
        if self.recorder is not None and self.conn.imu is not None:
            self.conditions.imu_expected = True
            self.conditions.last_imu_frame = self.clock.now()
            self.state.tasks.append(asyncio.create_task(self._record_loop(), name="recorder"))
        self.state.sight.start([name for name, *_ in self._temperature_instruments()], self.clock.now())
        self.state.tasks.append(asyncio.create_task(self._readings_loop(), name="readings"))
        self.state.tasks.append(asyncio.create_task(self._interlock_loop(), name="interlocks"))

    async def _record_loop(self) -> None:
        assert self.recorder is not None and self.conn.imu is not None
        rec = self.recorder
        name = self._imu_name()
        while True:
            try:
                async for batch in self.conn.imu.batches():
                    rec.add(batch)
                    self.conditions.last_imu_frame = self.clock.now()
                    self._mark_alive(name)
                    if rec.due():
                        await self._flush(rec)
                    elif rec.tail_due():
                        await rec.write_tail()
            except InstrumentLinkLost as exc:
                self._mark_lost(name, exc)
                self.journal.write("error", message=str(exc))
                await self.clock.sleep(1.0)
            except InstrumentError as exc:
                self.journal.write("error", message=str(exc))
                await self._flush(rec)
                await self.clock.sleep(0.5)

    @staticmethod
    async def _flush(rec: Recorder) -> None:
        # a refused write keeps its frames in the recorder (tried again at the next chunk); the storage
        # has told the engine, which ends the run: the recorder goes on taking frames meanwhile
        with contextlib.suppress(StorageFailure):
            await rec.flush()

    def _imu_name(self) -> str:
        """The rig file's name of its IMU (``imu`` in the shipped rig files, but the rig file decides)."""
        return next((name for name, _ in self.conn.instances("imu")), "imu")

    async def _readings_loop(self) -> None:
        # one loop per instrument: a driver backing off from a lost link holds its own readings for
        # seconds, and must not hold up the others' (a thermometer still judges the chamber meanwhile)
        await asyncio.gather(self._imu_readings(), *(self._instrument_readings(name, drv, role, read)
                                                     for name, drv, role, read in self._temperature_instruments()))

    async def _imu_readings(self) -> None:
        while True:
            if self.recorder is not None and self.recorder.stats.last_temperatures:
                fog, acc, board = (self.recorder.stats.last_temperatures + [None] * 3)[:3]
                self.journal.write("reading", instrument=self._imu_name(), quantity="temperature", value=fog,
                                   accelerometer=acc, board=board, unit="degC")
            await self.clock.sleep(self.rig.recording.reading_interval)

    async def _instrument_readings(self, name: str, drv: Any, role: str,
                                   read: Callable[[Any], Awaitable[Any]]) -> None:
        while True:
            await self._read_one(name, drv, role, read)
            await self.clock.sleep(self.rig.recording.reading_interval)

    async def read_temperatures(self) -> None:
        """Read every instrument whose kind reads a temperature (controllers, thermometers), once."""
        for name, drv, role, read in self._temperature_instruments():
            await self._read_one(name, drv, role, read)

    async def _read_one(self, name: str, drv: Any, role: str, read: Callable[[Any], Awaitable[Any]]) -> None:
        """One reading of one instrument; the interlocks judge the hottest controller and the hottest thermometer."""
        value = await self._reading(name, lambda: read(drv))
        if value is None:
            return
        self.state.temperatures[name] = (role, value)
        controllers = [v for r, v in self.state.temperatures.values() if r == "controller"]
        thermometers = [v for r, v in self.state.temperatures.values() if r == "thermometer"]
        if controllers:
            self.conditions.controller_c = max(controllers)
        if thermometers:
            self.conditions.thermometer_c = max(thermometers)

    def _temperature_instruments(self) -> list[tuple[str, Any, str, Callable[[Any], Awaitable[Any]]]]:
        """(name, driver, role, read) of every instrument whose kind reads a temperature."""
        return [(name, drv, *kind.temperature) for kind in KINDS.values() if kind.temperature is not None
                for name, drv in self.conn.instances(kind.name)]

    def temperatures_for(self, instrument: str) -> list[float]:
        """The latest readings that judge ``instrument``'s chamber: its own and every thermometer's."""
        own = [v for n, (_, v) in self.state.temperatures.items() if n == instrument]
        return own + [v for n, (r, v) in self.state.temperatures.items() if r == "thermometer" and n != instrument]

    async def _reading(self, name: str, read: Callable[[], Awaitable[Any]]) -> float | None:
        """One temperature reading into the journal (°C), or None with the failure handled."""
        try:
            value = await read()
        except InstrumentLinkLost as exc:
            self._mark_lost(name, exc)
            return None
        except InstrumentError as exc:
            self.journal.write("error", message=str(exc))
            return None
        celsius = float(getattr(value, "celsius", value))
        self._mark_alive(name)
        self.journal.write("reading", instrument=name, quantity="temperature", value=celsius, unit="degC")
        if (blind_s := self.state.sight.read(name, self.clock.now())) is not None:
            self.journal.write("interlock_sighted", instrument=name, blind_s=blind_s)
        return celsius

    def _mark_lost(self, role: str, exc: Exception) -> None:
        # an instrument counts as lost until it answers again; the interlock clears with it
        self.state.lost[role] = str(exc)
        self.conditions.lost_instrument = next(iter(self.state.lost.values()))

    def _mark_alive(self, role: str) -> None:
        if self.state.lost.pop(role, None) is not None:
            self.conditions.lost_instrument = next(iter(self.state.lost.values()), None)

    async def _interlock_loop(self) -> None:
        next_disk_check = self.clock.now()
        self.conditions.data_dir = str(self.run_dir)
        while True:
            await self.clock.sleep(1.0)
            self.conditions.now = self.clock.now()
            if self.rig.safety.min_free_disk > 0 and self.conditions.now >= next_disk_check:
                next_disk_check = self.conditions.now + self.DISK_CHECK_S
                with contextlib.suppress(OSError):
                    self.conditions.free_disk = float(free_bytes(self.run_dir))
            self._note_blind()
            trips = interlocks.check(self.rig.safety, self.conditions)
            names = {t.name for t in trips}
            for trip in trips:
                if trip.name not in self.state.active_trips:
                    self.state.active_trips.add(trip.name)
                    await self._trip(trip)
            cleared = self.state.active_trips - names
            for name in cleared:
                self.state.active_trips.discard(name)
                self.journal.write("interlock_clear", name=name)
            held = self.control.paused and self.state.abort_reason is None
            if cleared and held and not self.state.active_trips and self.unattended:
                self.control.request_resume()

    def _note_blind(self) -> None:
        """Journal each temperature the interlocks have gone without (a link outage the driver's
        back-off bridges raises nothing, yet nothing judges the chamber meanwhile)."""
        overdue = self.state.sight.overdue(self.conditions.now)
        if not overdue:
            return
        roles = {role for _, _, role, _ in self._temperature_instruments()}
        judging = [n for n in interlocks.TEMPERATURE_INTERLOCKS
                   if n != "disagreement" or roles >= {"controller", "thermometer"}]
        for name, since in overdue:
            self.journal.write("interlock_blind", instrument=name, interlocks=judging, since=since)

    async def _trip(self, trip: interlocks.Trip) -> None:
        # the instruments that go safe on this interlock (the heaters on over-temperature) take the
        # teardown's path, read back, before the run is held or ended
        self.journal.write("interlock", name=trip.name, message=trip.message, reaction=trip.reaction)
        await self.safe.bring_all(trip=trip.name)
        if trip.reaction == "abort":
            self.control.request_abort(f"interlock {trip.name}: {trip.message}", by="interlock")
        else:
            self.control.request_pause(f"interlock {trip.name}: {trip.message}")
