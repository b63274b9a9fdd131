"""Mistakes a user can make on the command line: a clear message and exit 2, never a traceback."""

from __future__ import annotations

import argparse

import pytest

from rig.cli import build_parser, main


@pytest.fixture
def at_repo(monkeypatch, repo, tmp_path):
    monkeypatch.chdir(repo)
    return tmp_path


def _run(argv, capsys):
    rc = main(argv)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    return rc, cap.err


def test_speed_without_sim_is_refused(at_repo, capsys):
    # not a traceback: ValueError: --speed only applies to a simulated rig, exit 1
    rc, err = _run(["run", "procedures/self_noise.yaml", "--speed", "1000", "--sensor", "0083",
                    "--runs-dir", str(at_repo / "runs")], capsys)
    assert rc == 2
    assert "--speed: only applies to a simulated rig (--sim)" in err
    assert not (at_repo / "runs").exists()


def test_run_without_sensor_is_refused_with_the_known_serials(at_repo, capsys):
    # not a traceback: KeyError: "unknown sensor serial 'None' ..."
    rc, err = _run(["run", "procedures/self_noise.yaml", "--sim", "--runs-dir", str(at_repo / "runs")], capsys)
    assert rc == 2
    assert "--sensor: a run needs the serial of the unit on the rig (known: 0024, 0025" in err
    assert "'None'" not in err


def test_unknown_sensor_names_the_option_without_a_made_up_position(at_repo, capsys):
    rc, err = _run(["run", "procedures/self_noise.yaml", "--sim", "--sensor", "9999",
                    "--runs-dir", str(at_repo / "runs")], capsys)
    assert rc == 2
    assert err.startswith("--sensor: unknown sensor serial '9999'")  # not '--sensor:1:1:'


def test_prompts_without_a_terminal_say_time_once(at_repo, capsys, monkeypatch):
    monkeypatch.setattr("sys.stdin.isatty", lambda: False)
    rc, err = _run(["run", "procedures/fog_tilt_table.yaml", "--sim", "--sensor", "0083",
                    "--runs-dir", str(at_repo / "runs")], capsys)
    assert rc == 2
    assert "--yes: the procedure asks the operator 2 times and stdin" in err and "--yes:1:1:" not in err


def test_missing_answers_file(at_repo, capsys):
    rc, err = _run(["run", "procedures/fog_tilt_table.yaml", "--sim", "--sensor", "0083", "--answers",
                    "nosuch.yaml", "--runs-dir", str(at_repo / "runs")], capsys)
    assert rc == 2 and "nosuch.yaml:1:1: cannot read file" in err
    assert not (at_repo / "runs").exists()


def test_an_answer_that_is_no_choice_is_refused_before_the_run(at_repo, capsys):
    # before: the run started and failed when the prompt came
    answers = at_repo / "answers.yaml"
    answers.write_text("- ready\n- ready\n- yes please\n")
    rc, err = _run(["run", "procedures/fog_tilt_table.yaml", "--sim", "--sensor", "0083", "--answers",
                    str(answers), "--runs-dir", str(at_repo / "runs")], capsys)
    assert rc == 2
    assert f"{answers}:3:3: answer 3 is taken by no prompt of the procedure (2 prompts)" in err
    answers.write_text("position 1: maybe\nposition 2: ready\n")
    rc, err = _run(["run", "procedures/fog_tilt_table.yaml", "--sim", "--sensor", "0083", "--answers",
                    str(answers), "--runs-dir", str(at_repo / "runs")], capsys)
    assert rc == 2
    assert f"{answers}:1:13: answer 'maybe' is not one of ready, abort for prompt 1" in err
    assert not (at_repo / "runs").exists()


def test_runs_dir_that_cannot_be_created(at_repo, capsys):
    blocker = at_repo / "file"
    blocker.write_text("")
    rc, err = _run(["run", "procedures/self_noise.yaml", "--sim", "--sensor", "0083", "--set", "duration=1min",
                    "--runs-dir", str(blocker / "runs")], capsys)
    assert rc == 2 and err.startswith(f"--runs-dir: cannot create {blocker / 'runs'}")


def test_resume_of_an_unknown_run(at_repo, capsys):
    rc, err = _run(["resume", "20261214T021500Z-self_noise-0083", "--runs-dir", str(at_repo / "runs")], capsys)
    assert rc == 2
    assert err.startswith("rig resume: error: no run '20261214T021500Z-self_noise-0083'")


def test_resume_of_a_completed_run_says_so(at_repo, capsys):
    # before: exit 0 without a word (and, once --speed became optional, 'run.json: speed' exit 2)
    runs = at_repo / "runs"
    assert main(["run", "procedures/self_noise.yaml", "--sim", "--sensor", "0083", "--set", "duration=1min",
                 "--runs-dir", str(runs)]) == 0
    (run_dir,) = runs.glob("*-self_noise-0083")
    capsys.readouterr()
    rc, err = _run(["resume", run_dir.name, "--runs-dir", str(runs)], capsys)
    assert rc == 0
    assert "had already completed all" in err and "steps: nothing to resume" in err
    assert err.startswith(f"run {run_dir.name} ")


def test_sim_with_an_unknown_sensor(capsys):
    rc, err = _run(["sim", "--sensor", "9999"], capsys)
    assert rc == 2 and err.startswith("rig sim: error: unknown sensor serial '9999'")  # not the KeyError's repr


def test_validate_without_sensor_shows_a_placeholder(at_repo, capsys):
    assert main(["validate", "procedures/fog_tilt_table.yaml", "--rig", "config/rig.sim.yaml"]) == 0
    out = capsys.readouterr().out
    assert "put sensor <SERIAL> in position 1" in out and "put sensor  in" not in out


def _subparser(name: str) -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


@pytest.mark.parametrize("command", ["validate", "run", "resume", "batch"])
def test_every_option_has_help_and_no_machine_specific_default(command, repo):
    parser = _subparser(command)
    for action in parser._actions:
        if action.dest != "help":
            assert action.help, f"rig {command} {action.option_strings or action.dest}: no help"
    text = parser.format_help()
    assert "default None" not in text and str(repo) not in text


def test_a_list_parameter_in_brackets(at_repo, capsys):
    # a naive split on commas fails here: --set "temperatures=[30 degC, 40 degC]" ("cannot read '[30 degC'")
    for value in ("[30 degC, 40 degC]", "30 degC,40 degC"):
        assert main(["validate", "procedures/temperature_sweep.yaml", "--rig", "config/rig.sim.yaml",
                     "--set", f"temperatures={value}"]) == 0
        out = capsys.readouterr().out
        assert "30 degC" in out and "40 degC" in out and "45 degC" not in out


def test_a_damaged_run_index(at_repo, capsys):
    runs = at_repo / "runs"
    runs.mkdir()
    (runs / "index.sqlite").write_text("not a database\n")
    rc, err = _run(["run", "procedures/self_noise.yaml", "--sim", "--sensor", "0083", "--runs-dir", str(runs)],
                   capsys)
    assert rc == 2 and (f"{runs / 'index.sqlite'} is damaged: file is not a database (rig runs --repair rebuilds it "
                        "from the run directories)") in err
    assert [p.name for p in runs.iterdir()] == ["index.sqlite"]  # no run directory was made
    rc, err = _run(["runs", "--runs-dir", str(runs)], capsys)
    assert rc == 2 and "rig runs: error:" in err and "is damaged: file is not a database" in err


def test_a_negative_seed_is_refused_before_a_run_exists(at_repo, capsys):
    # before: the run directory was made, then the run failed 'could not connect the rig'
    with pytest.raises(SystemExit) as exc:
        main(["run", "procedures/self_noise.yaml", "--sim", "--sensor", "0083", "--seed", "-1",
              "--runs-dir", str(at_repo / "runs")])
    assert exc.value.code == 2
    assert "argument --seed: must be 0 or above, got '-1'" in capsys.readouterr().err
    assert not (at_repo / "runs").exists()
