"""One registry of analysis methods: the procedure schema, ``rig analyze``, the engine, the worker jobs
and the certificate read it, and adding a method is one module and one registry line."""

from __future__ import annotations

import argparse
import json

import pytest
from pydantic import BaseModel

from rig.cli import build_parser, main
from rig.methods.parameters import Parameters
from rig.methods.registry import CERTIFICATE_STEP, METHODS, contributing
from rig.methods.spec import resolve
from rig.run_dir import RunDir
from rig.yaml_source import DiagnosticError
from tests import method_mean_level
from tests.engine_runs import plan_for, run


def _analyze_commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    top = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    analyze = top.choices["analyze"]
    return next(a for a in analyze._actions if isinstance(a, argparse._SubParsersAction)).choices


@pytest.fixture
def mean_level(monkeypatch: pytest.MonkeyPatch) -> None:
    """The test's method in the registry: the one line adding a method takes."""
    monkeypatch.setitem(METHODS, method_mean_level.SPEC.name, method_mean_level.SPEC)


def test_every_registered_method_has_a_rig_analyze_command():
    assert set(METHODS) <= set(_analyze_commands())


@pytest.mark.parametrize("name", list(METHODS))
def test_every_registered_method_can_be_named_in_a_procedure(tmp_path, name):
    plan = plan_for(tmp_path, f"""
        procedure: one-method
        requires: [imu]
        steps:
          - record: {{duration: 10 s, label: noise/ambient}}
          - analyze: {{method: {name}}}
        """)
    step = plan.actions[-1]
    assert step.kind == "analyze" and step.args.method == name


@pytest.mark.parametrize("name", list(METHODS))
def test_every_declaration_names_importable_models_and_functions(name):
    spec = METHODS[name]
    assert callable(resolve(spec.runner))
    assert issubclass(spec.result_model(), BaseModel)
    assert issubclass(spec.parameter_model(), Parameters)
    assert spec.channel_job is None or callable(resolve(spec.channel_job))
    assert spec.default_channel is None or spec.takes_channel(spec.default_channel)
    assert spec.patterns and all(p.format(channel="HJX") for p in spec.patterns)


def test_the_certificate_takes_its_method_lists_from_the_registry():
    from rig.certificate import compose, methods
    from rig.certificate.beyond import BEYOND_RESULTS
    from rig.certificate.orientation import EARTH_METHODS

    assert compose.CALIBRATION_METHODS == ("tilt", "step", "earth-rotation", "gravity", "earth-multiposition",
                                           "gravity-multiposition")
    assert set(methods.MULTIPOSITION) == {"earth-multiposition", "gravity-multiposition"}
    assert set(BEYOND_RESULTS) == {"accelerometer-tilt", "tilt-crosscheck", "cross-axis", "earth-multiposition",
                                   "gravity-multiposition"}
    assert EARTH_METHODS == ("earth-rotation", "gravity")
    # the noise parts the composer reads are the registry's noise methods, with their result models
    assert {m: methods.NOISE_MODELS[m] for m in contributing("noise")} == {
        m: METHODS[m].result_model() for m in contributing("noise")}
    assert set(methods.NOISE_MODELS) == set(contributing("noise"))


def test_the_worker_jobs_are_the_noise_methods_of_the_registry():
    from rig.engine.analysis_steps import NOISE_METHODS

    assert NOISE_METHODS == ("allan", "psd", "temperature", "ord")


def _refusal(tmp_path, step: str) -> str:
    with pytest.raises(DiagnosticError) as exc:
        plan_for(tmp_path, f"""
            procedure: bad
            requires: [imu]
            steps:
              - record: {{duration: 10 s, label: tilt/HJY/pos1}}
              - analyze: {step}
            """)
    return str(exc.value)


def test_the_schema_refuses_what_the_method_does_not_take(tmp_path):
    # a parameter of another method, at its own key
    assert "pool" in (msg := _refusal(tmp_path, "{method: tilt, channel: HJY, pool: true}")) and ":5:" in msg
    assert "takes no channel" in _refusal(tmp_path, "{method: earth-rotation, channel: HJX}")
    msg = _refusal(tmp_path, "{method: noise-types}")
    assert "unknown analysis method 'noise-types'" in msg and all(m in msg for m in [*METHODS, CERTIFICATE_STEP])
    assert "height" in _refusal(tmp_path, "{method: step, channel: HNZ, height: 0.662}")  # a length needs its unit


def test_a_step_parameter_reaches_the_plan_in_canonical_units(tmp_path):
    plan = plan_for(tmp_path, """
        procedure: step-height
        requires: [imu]
        steps:
          - analyze: {method: step, channel: HNZ, height: 0.662 mm}
          - analyze: {method: allan, pool: true}
        """)
    assert plan.actions[0].args.height == pytest.approx(0.662e-3)
    assert plan.actions[1].args.pool is True


# ------------------------------------------------------------------------- a method added by a test
PROCEDURE = """
    procedure: mean-level
    requires: [imu]
    steps:
      - record: {duration: 20 s, label: level/a}
      - record: {duration: 5 s, label: other}
      - analyze: {method: mean-level, channel: HNZ, offset: 2.5, name: level-HNZ}
    """


def test_a_method_added_by_one_module_and_one_registry_line_runs_from_a_procedure_and_rig_analyze(
        mean_level, tmp_path, capsys):
    assert "mean-level" in _analyze_commands()
    out = run(plan_for(tmp_path, PROCEDURE), tmp_path)
    assert out.status == "completed", out.message
    stored = json.loads((out.run_dir / "results" / "level-HNZ.json").read_text())
    assert stored["selection"] == "level/*" and stored["channel"] == "HNZ"
    assert stored["n_samples"] == 2000  # the 20 s of level/a at 100 Hz, not the other recording
    # the run's own plan keeps the method's parameter (what a resume runs again)
    assert RunDir(out.run_dir).plan().actions[-1].args.params == {"offset": 2.5}

    capsys.readouterr()
    assert main(["analyze", "mean-level", str(out.run_dir), "--channel", "HNZ", "--set", "offset=2.5",
                 "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert cli["mean"] == stored["mean"] and cli["n_samples"] == stored["n_samples"]
    assert main(["analyze", "mean-level", str(out.run_dir), "--channel", "HNZ", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["mean"] == pytest.approx(stored["mean"] - 2.5)
    # its parameter is validated by its own model, as in a procedure
    assert main(["analyze", "mean-level", str(out.run_dir), "--set", "speed=3"]) == 2
    assert "speed" in capsys.readouterr().err


def test_without_its_registry_line_the_method_is_unknown(tmp_path):
    with pytest.raises(DiagnosticError, match="unknown analysis method 'mean-level'"):
        plan_for(tmp_path, PROCEDURE)
    assert "mean-level" not in _analyze_commands()
