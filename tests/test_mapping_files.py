"""Every YAML file Sixcal reads as one model (rig file, limits, laboratory, monitor limits) refuses a
document that is not a mapping, naming the file at line 1, column 1."""

from __future__ import annotations

import pytest

from rig.certificate.laboratory import load_lab
from rig.certificate.limits import load_limits
from rig.config import load_rig
from rig.monitor.limits import load_monitor_limits
from rig.yaml_source import DiagnosticError


@pytest.mark.parametrize(("load", "what"), [(load_rig, "a rig file"), (load_limits, "a limits file"),
                                            (load_lab, "a laboratory file"),
                                            (load_monitor_limits, "a monitor limits file")])
def test_a_list_instead_of_a_mapping_is_refused_at_its_place(tmp_path, load, what):
    path = tmp_path / "file.yaml"
    path.write_text("- one\n- two\n")
    with pytest.raises(DiagnosticError) as err:
        load(path)
    shown = str(err.value)
    assert f"{path}:1:1" in shown and f"{what} must be a mapping" in shown
