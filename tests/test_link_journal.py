"""Link outages and reconnects, and the time the interlocks had no temperature to judge, are journal
events and in the run summary: an outage that the driver's back-off bridges must not show only in
``run.log``, nor may the over-temperature interlock judge the last value it had meanwhile without a word.
"""

from __future__ import annotations

import asyncio

import pytest

from drivers.backoff import retry_with_backoff
from drivers.base import InstrumentLinkLost
from drivers.clock import ManualClock
from drivers.link import LinkChange, LinkStatus
from rig.config import DEFAULT_SIM_RIG
from rig.engine.events import InterlockBlind, InterlockSighted, LinkLost, LinkRestored
from rig.engine.journal import read_journal
from rig.run_summary import summary_lines
from tests.engine_runs import go, plan_for

SOAK = """
    procedure: soak
    requires: [imu, temperature, multimeter]
    steps:
      - record: 5 min
    """


def _outage(sim_name: str, seconds: float, after: float = 120.0):
    async def unplug(engine):
        await engine.clock.sleep(after)
        sim = engine.conn.sim.sims[sim_name]
        sim.faults.drop_link = True
        await engine.clock.sleep(seconds)
        sim.faults.drop_link = False

    return unplug


def test_a_controller_outage_the_backoff_bridges_is_journalled_with_the_blind_interval(tmp_path):
    # 8 s: the controller driver's six tries (0.2 s ... 3.2 s apart) reconnect before it gives up,
    # so no error and no interlock trip: only the journal's link events tell of it
    out = go(plan_for(tmp_path, SOAK), DEFAULT_SIM_RIG, tmp_path, _outage("temperature", 8.0))
    assert out.status == "completed", out.message
    events = list(read_journal(out.run_dir))
    lost = [e for e in events if isinstance(e, LinkLost)]
    back = [e for e in events if isinstance(e, LinkRestored)]
    assert [e.instrument for e in lost] == [e.instrument for e in back] == ["temperature"]
    assert "link lost" in lost[0].reason
    assert 0 < back[0].outage_s <= 8.0 and back[0].ts > lost[0].ts
    blind = next(e for e in events if isinstance(e, InterlockBlind) and e.instrument == "temperature")
    assert blind.interlocks == ["over_temperature", "disagreement"]
    sighted = next(e for e in events if isinstance(e, InterlockSighted) and e.instrument == "temperature")
    # no reading from the one due at `since` until the controller answered again
    assert sighted.blind_s == pytest.approx(sighted.ts - blind.since) and 8.0 <= sighted.blind_s < 20.0
    assert not [e for e in events if e.event == "interlock"]  # nothing tripped: it was only blind

    lines, _ = summary_lines(out.run_dir)
    at = lines.index("link outages: 1")
    assert lines[at + 1].endswith(f"; back after {back[0].outage_s:.1f} s") and " temperature: " in lines[at + 1]
    blind_lines = lines[lines.index(next(x for x in lines if x.startswith("interlocks without a reading: "))):]
    assert any(f"temperature: over_temperature, disagreement had no reading for {sighted.blind_s:.1f} s" in x
               for x in blind_lines)


def test_a_controller_outage_leaves_the_thermometer_read_at_its_interval(tmp_path):
    # one reading loop per instrument: before, the controller's back-off held up the multimeter's
    # reading too, and the over-temperature interlock had neither
    out = go(plan_for(tmp_path, SOAK), DEFAULT_SIM_RIG, tmp_path, _outage("temperature", 8.0))
    events = list(read_journal(out.run_dir))
    meter = [e.ts for e in events if e.event == "reading" and e.instrument == "multimeter"]
    assert max(b - a for a, b in zip(meter, meter[1:], strict=False)) == pytest.approx(10.0)
    assert [e.instrument for e in events if isinstance(e, InterlockBlind)] == ["temperature"]


def test_an_imu_link_outage_is_journalled(tmp_path):
    plan = plan_for(tmp_path, "procedure: quiet\nrequires: [imu]\nsteps:\n  - record: 5 min\n")
    out = go(plan, DEFAULT_SIM_RIG, tmp_path, _outage("imu", 2.0))
    events = list(read_journal(out.run_dir))
    assert [e.instrument for e in events if isinstance(e, LinkLost)] == ["imu"]
    assert [e.instrument for e in events if isinstance(e, LinkRestored)] == ["imu"]


def test_an_outage_still_open_at_the_end_is_summarised_as_such(tmp_path):
    rig = tmp_path / "rig.sim.yaml"
    text = DEFAULT_SIM_RIG.read_text()
    rig.write_text(text.replace("instrument_lost: {reaction: pause}", "instrument_lost: {reaction: abort}"))
    out = go(plan_for(tmp_path, SOAK, rig=rig), rig, tmp_path, _outage("temperature", 3600.0, after=200.0))
    assert out.status == "unsafe", out.message  # the heater-off could not be confirmed over the dead link
    lines, _ = summary_lines(out.run_dir)
    outage = lines[lines.index("link outages: 1") + 1]
    assert outage.endswith("; not back when the run ended")
    assert any(x.endswith("(until the run ended)") and " temperature: " in x for x in lines)


def test_the_backoff_tells_the_link_of_its_failures_and_of_the_success():
    clock = ManualClock(start=100.0)
    link = LinkStatus("temperature", "sim://controller-sim", clock)
    changes: list[LinkChange] = []
    stop = link.subscribe(changes.append)
    tries = iter([False, False, True])

    async def attempt() -> str:
        if not next(tries):
            raise InstrumentLinkLost("temperature", "sim://controller-sim", "connect failed")
        return "client"

    async def reconnect() -> str:
        link.lost("read register 1: link lost")  # what the driver saw first is the outage's reason
        return await retry_with_backoff(attempt, clock, first_delay=0.5, link=link)

    assert asyncio.run(reconnect()) == "client"
    assert [(c.up, c.reason, c.down_s) for c in changes] == [(False, "read register 1: link lost", 0.0),
                                                              (True, "", 1.5)]
    stop()
    link.lost("again")
    assert len(changes) == 2 and link.outages == 2
