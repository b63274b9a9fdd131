"""Reference equipment: which the plan relies on (named by the instrument kinds' actions), each one
listed in the rig file and its calibration not expired."""

from __future__ import annotations

from rig.config import reference_due_marks
from rig.procedure.resolution import Resolution
from rig.yaml_source import Mark


class References(Resolution):
    """The reference checks of a resolution."""

    def use_reference(self, name: str, mark: Mark) -> None:
        self.references_used.setdefault(name, mark)

    def check_references(self) -> None:
        due_marks = reference_due_marks(self.rig_doc) if self.rig_doc is not None else {}
        rig_name = str(self.rig_doc.path) if self.rig_doc is not None else "rig"
        for name, used_at in sorted(self.references_used.items()):
            ref = self.rig.references.get(name)
            if ref is None:
                self.error(used_at, f"reference equipment '{name}' is not listed in the rig's 'references'")
                continue
            if ref.calibration_due < self.today:
                mark = due_marks.get(name, Mark(rig_name, 1, 1))
                self.error(
                    mark,
                    f"calibration of reference '{name}' ({ref.description}) expired on {ref.calibration_due} "
                    f"(needed by the step at {used_at})",
                )
