"""A run directory is input like any other: each crafted file that could make
``rig certificate``, ``rig show`` or the TUI's History fail (a traceback, a hang, another run's result
or a foreign file's hash on a certificate) is refused with the file (and line) named and exit 2, and
nothing is written before the refusal."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from rig.cli import main
from rig.history import History
from tests.crafted_runs import RESULT, copy_run, edit_journal, edit_result, make_base_run


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    return make_base_run(tmp_path_factory.mktemp("base"))


@pytest.fixture
def crafted(base, tmp_path) -> Path:
    return copy_run(base, tmp_path / "copy")


def _certificate(capsys, run_dir: Path, *more: str) -> tuple[int, str]:
    rc = main(["certificate", str(run_dir), "--out", str(run_dir.parent.parent / "out"), *more])
    return rc, capsys.readouterr().err


def _no_number_drawn(run_dir: Path) -> bool:
    return History(run_dir.parent / "index.sqlite").next_number("0083").endswith("-000001")


def test_the_untouched_copy_is_certified(crafted, capsys):
    rc, err = _certificate(capsys, crafted)
    assert rc == 0, err
    assert len(list((crafted.parent.parent / "out").glob("certificate-*"))) == 3


def test_an_alias_bomb_in_the_plan_is_refused_at_its_first_alias(crafted, capsys):
    # five levels of ten: 100,000 values from a file of 200 bytes (eight levels grew past 900 MB)
    levels = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    levels += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 5)]
    plan = crafted / "procedure.yaml"
    plan.write_text("\n".join(levels) + "\n" + plan.read_text().replace("parameters: {}", "parameters: {p: *a4}"))
    rc, err = _certificate(capsys, crafted)
    assert rc == 2 and "Traceback" not in err
    assert f"{plan}:2:" in err and "'*alias' references (limits.max_yaml_aliases)" in err


@pytest.mark.parametrize("where", ["result", "journal"])
def test_deep_nesting_is_a_located_error_not_a_recursion_error(crafted, capsys, where):
    deep = "[" * 100_000 + "]" * 100_000
    if where == "result":
        (crafted / RESULT).write_text('{"method": "tilt", "steps": ' + deep + "}")
        expected = f"{crafted / RESULT}:1:"
    else:
        n = len((crafted / "journal.jsonl").read_text().splitlines())
        with open(crafted / "journal.jsonl", "a") as fh:
            fh.write('{"ts": 1, "utc": "x", "event": "note", "x": ' + deep + "}\n")
        expected = f"{crafted / 'journal.jsonl'}:{n + 1}:"
    rc, err = _certificate(capsys, crafted)  # was: RecursionError
    assert rc == 2 and "Traceback" not in err
    assert expected in err and "nested more than 64 levels deep" in err


@pytest.mark.parametrize("bad", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_a_non_finite_scale_factor_is_refused_before_anything_is_written(crafted, capsys, bad):
    edit_result(crafted, lambda r: {**r, "scale_factor": "@"})
    path = crafted / RESULT
    path.write_text(path.read_text().replace('"@"', bad))
    rc, err = _certificate(capsys, crafted)  # was: the PDF, then sqlite3.IntegrityError (or a StationXML error)
    assert rc == 2 and "Traceback" not in err
    assert f"{path}:1:" in err and f"{bad.lstrip('-')} is not a finite number" in err
    assert not (crafted.parent.parent / "out").exists()
    assert _no_number_drawn(crafted)


def test_a_huge_journal_line_is_refused_naming_the_line(crafted, capsys):
    n = len((crafted / "journal.jsonl").read_text().splitlines())
    with open(crafted / "journal.jsonl", "a") as fh:
        fh.write(json.dumps({"ts": 1.0, "utc": "x", "event": "note", "text": "x" * (2 << 20)}) + "\n")
    rc, err = _certificate(capsys, crafted)
    assert rc == 2 and "Traceback" not in err
    assert f"journal.jsonl:{n + 1}:1: a line of more than 1048576 bytes" in err


@pytest.mark.parametrize("how", ["relative", "absolute"])
def test_a_result_file_outside_the_runs_results_is_refused(crafted, tmp_path, capsys, how):
    other = tmp_path / "copy" / "runs" / "other_run"
    other.mkdir()
    (crafted / RESULT).rename(other / "result.json")
    named = "../other_run/result.json" if how == "relative" else str(other / "result.json")

    def elsewhere(r: dict) -> dict:
        if r["event"] == "analysis" and r["method"] == "tilt":
            r["result"]["file"] = named
        return r

    edit_journal(crafted, elsewhere)
    rc, err = _certificate(capsys, crafted)  # was: a certificate of the other run's result
    assert rc == 2 and "Traceback" not in err
    assert f"leads out of {crafted}/results/" in err


def test_a_data_file_that_leads_out_of_the_run_is_refused(crafted, tmp_path, capsys):
    data = sorted(p for p in (crafted / "data").rglob("*") if p.is_file())[0]
    foreign = tmp_path / "foreign.mseed"
    data.rename(foreign)
    data.symlink_to(foreign)
    rc, err = _certificate(capsys, crafted)  # was: the foreign file's hash on the certificate
    assert rc == 2 and "Traceback" not in err
    assert f"{data}:1:1: data file leads out of {crafted}/data/" in err


def test_certificate_all_leaves_out_a_damaged_run_and_certifies_the_rest(base, tmp_path, capsys):
    good = copy_run(base, tmp_path / "all")
    bad = good.parent / "damaged"
    shutil.copytree(good, bad)
    (bad / "run.json").write_text("[1]")
    rc = main(["certificate", "--all", str(good.parent), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 0, err  # was: TypeError from run.json's ["sensor"]
    assert f"rig certificate: {bad} left out: {bad}/run.json:1:1: run.json must be a JSON object" in err
    assert len(list((tmp_path / "out").glob("certificate-*.pdf"))) == 1


def test_repair_skips_crafted_runs_and_certificate_files_and_rebuilds_the_rest(base, tmp_path, capsys):
    good = copy_run(base, tmp_path / "repair")
    runs = good.parent
    nested, outside = runs / "nested", runs / "outside"
    shutil.copytree(good, nested)
    shutil.copytree(good, outside)
    (nested / RESULT).write_text('{"method": "tilt", "steps": ' + "[" * 100_000 + "]" * 100_000 + "}")
    (outside / RESULT).unlink()
    (outside / RESULT).symlink_to(good / RESULT)  # another run's result
    deep_cert = sorted(good.glob("certificate-*.json"))[0]
    deep_cert.write_text("[" * 5000 + "]" * 5000)
    (runs / "index.sqlite").write_bytes(b"no sqlite file\n" * 40)  # a new index restores certificate numbers
    rc = main(["runs", "--repair", "--runs-dir", str(runs)])
    err = capsys.readouterr().err
    assert rc == 0 and "Traceback" not in err  # was: RecursionError
    assert "rebuilt the rows of 1 run(s) and 1 result(s)" in err
    assert f"skipped {nested}: {nested / RESULT}:1:92: nested more than 64 levels deep" in err
    assert f"skipped {outside}: {outside / RESULT}:1:1: result named in the journal leads out of {outside}/results/" in err
    assert f"skipped {deep_cert}: not a certificate this version reads ({deep_cert}:1:65: nested more than 64" in err
