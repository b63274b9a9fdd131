"""Shared fixtures: the repository's configuration files and a helper to write small procedures."""

from __future__ import annotations

import asyncio
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from drivers.sim.world import World

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def repo() -> Path:
    return REPO


@pytest.fixture
def write(tmp_path: Path):
    """write('name.yaml', '''yaml''') -> path, with the text dedented."""

    def _write(name: str, text: str) -> Path:
        p = tmp_path / name
        p.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
        return p

    return _write


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "real_time: run this async test on a plain asyncio loop (real sockets, threads, subprocesses)"
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """For ``make test`` (pytest-xdist, ``--dist loadgroup --no-loadscope-reorder``): a module's tests
    share a worker unless they name an ``xdist_group`` of their own, so a module-scoped fixture is
    built once, not once per worker; and the campaign groups, the longest, are handed out first, so
    that no worker starts one while the other has nothing left to do."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::", 1)[0]))
    heavy = {_group_of(item) for item in items if item.get_closest_marker("campaign") is not None}
    items.sort(key=lambda item: _group_of(item) not in heavy)  # stable: the rest keep their order


def _group_of(item: pytest.Item) -> str:
    # as pytest-xdist names the group of an item with several marks
    names = {str(m.args[0] if m.args else m.kwargs.get("name", "default")) for m in item.iter_markers("xdist_group")}
    return "_".join(sorted(names))


def pytest_asyncio_loop_factories(config: pytest.Config, item: pytest.Item):
    """Every async test runs on virtual time (the simulated rig's ground) unless marked real_time."""
    from drivers.virtual_time import VirtualTimeLoop

    if item.get_closest_marker("real_time"):
        return {"real": asyncio.new_event_loop}
    return {"virtual": VirtualTimeLoop}


@pytest.fixture(scope="session")
def run_sim_campaign():
    """run(procedure, runs_dir, overrides, **start_run_options) -> run directory of a completed run on the
    simulated rig (e.g. ``on_engine=lambda e: sims.append(e.conn.sim)`` to reach its world)."""
    from drivers.virtual_time import run_virtual
    from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG, load_rig_doc, load_sensors
    from rig.engine.operator import ScriptedOperator
    from rig.procedure import load_plan
    from rig.procedure.resolver import parse_overrides
    from rig.sessions import start_run

    def run(procedure: Path, runs_dir: Path, overrides: list[str], sensor: str = "0083", **kw) -> Path:
        rig, doc = load_rig_doc(DEFAULT_SIM_RIG)
        spec = load_sensors(DEFAULT_SENSORS).get(sensor)
        plan = load_plan(procedure, rig, rig_doc=doc, sensor=spec, overrides=parse_overrides(overrides))
        out = run_virtual(start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                                    sensor_serial=sensor, runs_dir=runs_dir, operator=ScriptedOperator(),
                                    unattended=True, **kw))
        assert out.status == "completed", f"run {out.status}: {out.message}"
        return out.run_dir

    return run


@dataclass(frozen=True)
class SimRun:
    """A completed run on the simulated rig, and the simulated world it ran in (its drawn truth)."""

    run_dir: Path
    world: World


@pytest.fixture(scope="session")
def certificate_campaign(tmp_path_factory: pytest.TempPathFactory, run_sim_campaign) -> SimRun:
    """procedures/certificate_campaign.yaml, shortened (HJZ tilt table, earth reference, self-noise), ending
    in its certificate: run once per session for the modules that only read it (test_certificate.py,
    test_stationxml.py: mark them ``xdist_group("certificate_campaign")`` so one worker runs them all).
    A test that changes the run works on a copy."""
    sims: list[Any] = []
    run = run_sim_campaign(REPO / "procedures/certificate_campaign.yaml",
                           tmp_path_factory.mktemp("certificate-campaign") / "runs",
                           ["steps=4", "earth=12 min", "noise=10 min", "customer=Geophysik LMU", "received=2026-12-01"],
                           on_engine=lambda e: sims.append(e.conn.sim))
    return SimRun(run, sims[0].world)
