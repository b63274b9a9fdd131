"""The ``rig`` command line starts without the heavy libraries.

Each check runs in a fresh interpreter (a module imported by an earlier test would hide an import),
and lists the top-level packages in ``sys.modules`` after the step. Importing ``rig.cli``, building the
parser, ``rig --help`` and ``rig validate`` (which validates fully: rig file, procedure, plan) bring in
none of the analysis, recording, plotting, Modbus or TUI libraries; the parser not even pydantic.
``bench/bench_startup.py`` times the same commands.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rig.config import REPO_ROOT

HEAVY = {"numpy", "scipy", "obspy", "matplotlib", "textual", "pymodbus"}

REPORT = "\nimport json, sys\nprint(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))\n"


def loaded_after(code: str) -> set[str]:
    """The top-level packages imported once ``code`` has run in a fresh interpreter."""
    res = subprocess.run([sys.executable, "-c", code + REPORT], cwd=REPO_ROOT, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return set(json.loads(res.stdout.splitlines()[-1]))


def test_importing_rig_cli_and_building_the_parser_load_no_heavy_module() -> None:
    loaded = loaded_after("import rig.cli\nrig.cli.build_parser()")
    assert loaded & HEAVY == set()
    assert "pydantic" not in loaded  # the parser names default paths and choices only


def test_rig_help_loads_no_heavy_module() -> None:
    code = ("import contextlib, io, rig.cli\n"
            "for argv in (['--help'], ['validate', '--help']):\n"
            "    with contextlib.redirect_stdout(io.StringIO()) as out, contextlib.suppress(SystemExit):\n"
            "        rig.cli.main(argv)\n"
            "    assert 'usage: rig' in out.getvalue(), out.getvalue()\n")
    assert loaded_after(code) & HEAVY == set()


@pytest.mark.parametrize("procedure", ["procedures/fog_tilt_table.yaml", "procedures/campaign.yaml"])
def test_rig_validate_loads_no_heavy_module(procedure: str) -> None:
    code = ("import contextlib, io, rig.cli\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
            f"    status = rig.cli.main(['validate', {procedure!r}, '--sensor', '0083'])\n"
            "assert status == 0, status\n"
            "assert 'ETA' in out.getvalue(), out.getvalue()\n")
    assert loaded_after(code) & HEAVY == set()


def test_rig_validate_still_refuses_a_bad_procedure_without_heavy_modules(tmp_path: Path) -> None:
    """The light path validates as fully as before: a wrong value is reported at its line, exit 2."""
    bad = tmp_path / "bad.yaml"
    text = (REPO_ROOT / "procedures" / "self_noise.yaml").read_text()
    bad.write_text(text.replace('label: "noise/{label}"', 'label: "noise/{label}", speed: 3'))
    code = ("import contextlib, io, rig.cli\n"
            "with contextlib.redirect_stderr(io.StringIO()) as err:\n"
            f"    status = rig.cli.main(['validate', {str(bad)!r}])\n"
            "assert status == 2, status\n"
            f"assert {str(bad)!r} + ':' in err.getvalue(), err.getvalue()\n")
    assert loaded_after(code) & HEAVY == set()


def test_rig_sim_help_names_the_simulators_default_unit() -> None:
    """``rig sim`` states its default unit without importing the simulators: the same serial."""
    from rig.cli_sim import DEFAULT_SENSOR_HELP
    from rig.sim_rig import DEFAULT_SENSOR

    assert DEFAULT_SENSOR_HELP == DEFAULT_SENSOR
