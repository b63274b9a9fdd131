"""Runs started and resumed with what the engine is handed from above it.

:mod:`rig.engine.session` runs a plan on whatever rig it is given and imports neither the
simulators nor the certificate machinery; this module hands it both (:class:`RunServices`): the
simulated rig of a simulated rig file (rig/sim_rig.py, loaded only when a run needs it) and the
certificate of a procedure's ``certificate`` step (rig/certificate/issue.py). ``rig run``, ``rig
resume``, ``rig batch`` and the TUI start their runs here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from drivers.clock import Clock
from rig.config import RigConfig, SensorInventory, SensorSpec
from rig.engine import session
from rig.engine.services import RunServices, SimulatedInstruments
from rig.engine.session import RunOutcome
from rig.procedure.plan import Plan


def _simulate(rig: RigConfig, clock: Clock, *, inventory: SensorInventory, sensor: SensorSpec, seed: int,
              constants_seed: int | None) -> SimulatedInstruments:
    from rig.sim_rig import simulate_rig  # the simulators load only for a simulated rig

    return simulate_rig(rig, clock, inventory=inventory, sensor=sensor, seed=seed, constants_seed=constants_seed)


def _certify(run_dir: Path, index_wait: float) -> dict[str, Any]:
    from rig.certificate.issue import certify_own_run  # matplotlib, Typst and ObsPy load only for it

    return certify_own_run(run_dir, index_wait)


SERVICES = RunServices(simulators=_simulate, certify=_certify)


async def start_run(plan: Plan, **options: Any) -> RunOutcome:
    """:func:`rig.engine.session.start_run` (the same options) with the simulators and the certificate."""
    return await session.start_run(plan, services=SERVICES, **options)


async def resume_run(run_dir: Path, **options: Any) -> RunOutcome:
    """:func:`rig.engine.session.resume_run` (the same options) with the simulators and the certificate."""
    return await session.resume_run(run_dir, services=SERVICES, **options)
