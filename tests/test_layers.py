"""The layers of the code hold: the import-linter contracts of pyproject.toml are kept, every module of
rig/ sits in a layer, no import circle remains inside rig/, and the engine is handed the simulated rig
and the certificate rather than importing them."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import grimp
import pytest
from importlinter.api import read_configuration
from importlinter.contracts.forbidden import ForbiddenContract
from importlinter.contracts.layers import LayersContract

from drivers.virtual_time import run_virtual
from rig.config import DEFAULT_SENSORS, DEFAULT_SIM_RIG
from rig.engine import session
from rig.engine.journal import read_journal
from rig.engine.operator import ScriptedOperator
from tests.engine_runs import plan_for

REPO = Path(__file__).resolve().parent.parent
PYPROJECT = REPO / "pyproject.toml"
CONTRACTS = {"layers": LayersContract, "forbidden": ForbiddenContract}


@pytest.fixture(scope="module")
def config() -> dict:
    return read_configuration(str(PYPROJECT))


@pytest.fixture(scope="module")
def graph(config) -> grimp.ImportGraph:
    # lazy imports inside functions and TYPE_CHECKING imports are edges too, as lint-imports sees them
    return grimp.build_graph(*config["session_options"]["root_packages"], include_external_packages=False,
                             cache_dir=None)


def _kept(config: dict, graph: grimp.ImportGraph) -> dict[str, bool]:
    """Each contract of pyproject.toml checked on ``graph``: name -> kept."""
    out = {}
    for options in config["contracts_options"]:
        contract = CONTRACTS[options["type"]](name=options["name"], session_options=config["session_options"],
                                              contract_options=options)
        out[options["name"]] = contract.check(copy.deepcopy(graph), verbose=False).kept
    return out


def _layer_modules(config: dict) -> list[str]:
    layers = next(c for c in config["contracts_options"] if c["type"] == "layers")["layers"]
    return [m.strip() for layer in layers for m in layer.replace("|", ":").split(":")]


def test_lint_imports_keeps_every_contract_with_no_import_ignored(config):
    assert {c["type"] for c in config["contracts_options"]} == {"layers", "forbidden"}
    assert not [c["name"] for c in config["contracts_options"] if c.get("ignore_imports")]
    lint = Path(sys.executable).with_name("lint-imports")
    done = subprocess.run([str(lint), "--config", str(PYPROJECT), "--no-cache"], cwd=REPO, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "2 kept, 0 broken" in done.stdout


def test_every_module_of_rig_sits_in_a_layer(config, graph):
    # a module in no layer would be unconstrained: anything could import it and it anything
    listed = _layer_modules(config)
    outside = sorted(m for m in graph.find_descendants("rig")
                     if not any(m == top or m.startswith(top + ".") for top in listed))
    assert outside == []


def test_no_import_circle_inside_rig(graph):
    rig = sorted({"rig", *graph.find_descendants("rig")})
    edges = {m: sorted(i for i in graph.find_modules_directly_imported_by(m) if i in rig) for m in rig}
    circles = _strongly_connected(edges)
    assert circles == [], "\n".join(f"{len(c)} modules, e.g. {' -> '.join(_one_circle(edges, c))}" for c in circles)


@pytest.mark.parametrize(("importer", "imported", "contract"), [
    ("rig.kinds.base", "rig.engine.journal", "Layers"),  # a kind naming an engine class
    ("rig.config", "rig.kinds.registry", "Layers"),  # the data model importing its plug-ins
    ("rig.engine.analysis_steps", "rig.cli_certificate", "Layers"),  # the engine importing the CLI
    ("rig.tui.catalog", "rig.cli_validate", "Layers"),  # the TUI importing the CLI
    ("drivers.imu50", "analysis.psd", "Layers"),  # drivers and analysis are independent
    ("rig.engine.instruments", "rig.sim_rig", "The real-rig path"),  # the engine choosing the simulators
    ("drivers.transport", "drivers.sim.world", "The real-rig path"),  # a real driver importing one
])
def test_the_contracts_catch_an_import_against_the_layers(config, graph, importer, imported, contract):
    assert all(_kept(config, graph).values())
    wrong = copy.deepcopy(graph)
    wrong.add_import(importer=importer, imported=imported, line_number=1, line_contents=f"import {imported}")
    broken = [name for name, kept in _kept(config, wrong).items() if not kept]
    assert any(name.startswith(contract) for name in broken), broken


def test_the_engine_given_no_simulators_refuses_a_simulated_rig_saying_so(tmp_path):
    plan = plan_for(tmp_path, "procedure: q\nrequires: [imu]\nsteps:\n  - record: 1 min\n")
    out = run_virtual(session.start_run(plan, rig_path=DEFAULT_SIM_RIG, sensors_path=DEFAULT_SENSORS,
                                        sensor_serial="0083", runs_dir=tmp_path / "runs", operator=ScriptedOperator(),
                                        unattended=True))
    assert out.status == "failed"
    assert out.message == "could not connect the rig: a simulated rig needs its simulators (rig.sessions starts " \
                          "runs with them)"
    assert [e.event for e in read_journal(out.run_dir)][-1] == "run_end"


def _one_circle(edges: dict[str, list[str]], group: list[str]) -> list[str]:
    """One import circle through the first module of a strongly connected ``group`` (breadth first)."""
    start = group[0]
    came: dict[str, str] = {}
    todo = [start]
    while todo:
        v = todo.pop(0)
        for w in edges[v]:
            if w == start:
                path = [v]
                while path[-1] != start:
                    path.append(came[path[-1]])
                return [start, *reversed(path[:-1]), start] if len(path) > 1 else [start, v, start]
            if w in group and w not in came:
                came[w] = v
                todo.append(w)
    return group


def _strongly_connected(edges: dict[str, list[str]]) -> list[list[str]]:
    """The import circles of ``edges``: strongly connected groups of two or more modules (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for v in edges:
        if v not in index:
            visit(v)
    return groups
