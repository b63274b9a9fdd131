"""A run directory's files read as untrusted input (``rig/run_input.py``): inside the run (or its
``results/``, ``data/``), regular files only (a FIFO is refused without being opened), JSON of bounded
nesting with finite numbers, errors at their file, line and column."""

from __future__ import annotations

import json
import math
import os

import pytest

from rig.run_input import (
    RunFileError,
    data_files,
    inside,
    load_run_json,
    non_finite,
    parse_json,
)


def _nested(depth: int) -> bytes:
    return b"[" * depth + b"]" * depth


def test_json_nests_up_to_the_procedure_files_limit(tmp_path):
    assert parse_json(_nested(64), "f") is not None
    with pytest.raises(RunFileError, match=r"^f:1:65: nested more than 64 levels deep"):
        parse_json(_nested(65), "f")
    # brackets inside strings are text, not nesting
    assert parse_json(json.dumps({"a": "[" * 500}).encode(), "f") == {"a": "[" * 500}
    with pytest.raises(RunFileError, match=r"^f:3:69: nested"):  # the 64th '[' is the 65th level
        parse_json(b"{\n\n" + b'"k": ' + _nested(70) + b"}", "f")


@pytest.mark.parametrize(("text", "column"), [
    (b'{"a": [1.0, NaN]}', 13), (b'{"a": Infinity}', 7), (b'{"a": -Infinity}', 7), (b'{"s": "NaN", "a": 1e999}', 19),
])
def test_a_number_that_is_not_finite_is_refused_at_its_place(text, column):
    with pytest.raises(RunFileError, match=rf"^f:1:{column}: .* is not a finite number"):
        parse_json(text, "f")
    assert parse_json(text, "f", finite=False) is not None  # a journal may hold a thermometer's NaN


def test_bad_json_and_bad_utf8_are_located():
    with pytest.raises(RunFileError, match=r"^f:2:1: not valid JSON"):
        parse_json(b'{"a": 1,\n}', "f")
    with pytest.raises(RunFileError, match=r"^f:1:8: not UTF-8 text"):
        parse_json(b'{"a": "\xff"}', "f")


def test_non_finite_names_the_key_path():
    assert non_finite({"a": [1.0, {"b": 2}], "c": "x"}) is None
    assert non_finite({"a": [1.0, {"b": math.nan}]}) == "a[1].b"
    assert non_finite([math.inf]) == "[0]"


def test_a_run_file_must_be_a_regular_file_inside_its_folder(tmp_path):
    run = tmp_path / "run"
    (run / "results").mkdir(parents=True)
    (run / "results" / "a.json").write_text("{}")
    (run / "b.json").write_text("{}")
    (tmp_path / "outside.json").write_text("{}")
    (run / "results" / "link.json").symlink_to(run / "results" / "a.json")  # within: followed
    (run / "results" / "out.json").symlink_to(tmp_path / "outside.json")
    os.mkfifo(run / "results" / "fifo.json")
    assert load_run_json(run, "results/link.json", folder="results") == {}
    assert inside(run, "results/a.json", folder="results") == run / "results" / "a.json"
    with pytest.raises(RunFileError, match=rf"results/out.json:1:1: file leads out of {run}/results/ "
                                           rf"\(to {tmp_path}/outside.json\): refused"):
        inside(run, "results/out.json", folder="results")
    with pytest.raises(RunFileError, match=f"leads out of {run}/results/"):
        inside(run, "results/../b.json", folder="results")
    with pytest.raises(RunFileError, match=f"leads out of {run}/results/"):
        inside(run, str(tmp_path / "outside.json"), folder="results")
    with pytest.raises(RunFileError, match=r"fifo.json:1:1: file is not a regular file \(a FIFO\)"):
        load_run_json(run, "results/fifo.json", folder="results")  # refused without being opened
    with pytest.raises(RunFileError, match=r"none.json:1:1: result named in the journal is missing"):
        inside(run, "results/none.json", folder="results", role="result named in the journal")


def test_a_results_folder_that_is_a_symlink_out_is_refused(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "a.json").write_text("{}")
    (run / "results").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(RunFileError, match="leads out of"):
        load_run_json(run, "results/a.json", folder="results")


def test_data_files_are_the_regular_files_of_the_data_tree(tmp_path):
    run = tmp_path / "run"
    (run / "data" / "2026" / "XX").mkdir(parents=True)
    for name in ("b.D", "a.D"):
        (run / "data" / "2026" / "XX" / name).write_bytes(b"x")
    assert data_files(run) == [run / "data/2026/XX/a.D", run / "data/2026/XX/b.D"]
    assert data_files(tmp_path / "no-run") == []
    (tmp_path / "foreign").mkdir()
    (run / "data" / "2026" / "YY").symlink_to(tmp_path / "foreign")
    with pytest.raises(RunFileError, match=f"2026/YY:1:1: data file leads out of {run}/data/"):
        data_files(run)
    (run / "data" / "2026" / "YY").unlink()
    os.mkfifo(run / "data" / "2026" / "XX" / "c.D")
    with pytest.raises(RunFileError, match=r"c.D:1:1: data file is not a regular file \(a FIFO\)"):
        data_files(run)
