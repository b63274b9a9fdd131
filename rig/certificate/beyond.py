"""The certificate's "beyond the reference method" section, from the runs' results of those methods.

Reads the results the engine wrote for ``accelerometer-tilt``, ``cross-axis``, ``earth-multiposition``,
``gravity-multiposition`` and ``tilt-crosscheck`` (the latest of each kind and channel) and turns them into the certificate's
model; None when the runs hold none of them.
"""

from __future__ import annotations

from analysis.cross_axis import AccelTiltResult, SensitivityMatrixResult
from analysis.earth_multiposition import EarthMultipositionResult
from analysis.gravity_multiposition import GravityMultipositionResult
from analysis.tilt_crosscheck import TiltCrossCheckResult
from rig.certificate.model import (
    AccelBias,
    BeyondScale,
    BeyondSection,
    CrossCheck,
    GyroBias,
    MisalignmentValue,
    SensitivityMatrix,
)
from rig.certificate.runs import certified_analyses
from rig.methods.registry import contributing
from rig.run_dir import RunDir
from rig.run_input import validated
from rig.units import RAD_S_TO_DEG_H


def _matrix(res: SensitivityMatrixResult, src: str) -> SensitivityMatrix:
    return SensitivityMatrix(
        triad=res.triad, method=res.method, channels=res.channels, diagonal=res.scale_factors,
        diagonal_sources=res.scale_factor_sources, sources=[src],
        misalignment=[MisalignmentValue(row=e.row, column=e.column, value_mrad=e.misalignment_rad * 1e3,
                                        expanded_mrad=e.uncertainty.expanded * 1e3, source=e.source)
                      for e in res.entries])


def _faces_matrix(gm: GravityMultipositionResult, src: str) -> SensitivityMatrix:
    chans = list(gm.accelerometers)
    return SensitivityMatrix(
        triad="accelerometer", method=gm.method, channels=chans,
        diagonal={c: a.scale_factor for c, a in gm.accelerometers.items()},
        diagonal_sources={c: "multi-position fit" for c in chans}, sources=[src],
        misalignment=[MisalignmentValue(row=c, column=o, value_mrad=m * 1e3,
                                        expanded_mrad=a.misalignment_expanded_rad[o] * 1e3, source="faces")
                      for c, a in gm.accelerometers.items() for o, m in a.misalignment_rad.items()])


#: the methods whose results this section shows
BEYOND_RESULTS = contributing("beyond")


def collect_beyond(runs: list[RunDir]) -> BeyondSection | None:
    """The section from every run's beyond-the-reference results; later runs replace earlier ones of the same kind."""
    accel: dict[str, BeyondScale] = {}
    matrices: dict[str, SensitivityMatrix] = {}
    biases: dict[str, GyroBias] = {}
    accel_biases: dict[str, AccelBias] = {}
    checks: dict[str, CrossCheck] = {}
    for run in runs:
        for found in certified_analyses(run):
            method, path = found.method, found.file
            if method not in BEYOND_RESULTS:
                continue
            data = run.result(path)
            src = f"{run.run_id}/{path.relative_to(run.path)}"
            if method == "accelerometer-tilt":
                a = validated(AccelTiltResult, data, path)
                accel[a.channel] = BeyondScale(channel=a.channel, method=a.method, scale_factor=a.scale_factor,
                                               expanded_uncertainty=a.uncertainty.expanded, unit=a.unit,
                                               result=a.uncertainty.result, n=a.n_steps, budget=a.uncertainty,
                                               sources=[src])
            elif method == "cross-axis":
                for key in ("gyro", "accelerometer"):
                    part = data.get(key) if isinstance(data, dict) else None
                    matrices[key] = _matrix(validated(SensitivityMatrixResult, part, path, f"{key}."), src)
            elif method == "gravity-multiposition":
                gm = validated(GravityMultipositionResult, data, path)
                for ch, face in gm.accelerometers.items():
                    accel_biases[ch] = AccelBias(
                        channel=ch, method=gm.method, scale_factor=face.scale_factor,
                        scale_factor_expanded=face.uncertainty.expanded, bias_mg=face.bias_mg,
                        bias_expanded_mg=face.bias_uncertainty.expanded / gm.gravity * 1e3,
                        n_positions=face.n_positions, sources=[src])
                matrices["accelerometer (faces)"] = _faces_matrix(gm, src)
            elif method == "earth-multiposition":
                e = validated(EarthMultipositionResult, data, path)
                for ch, g in e.gyros.items():
                    biases[ch] = GyroBias(channel=ch, method=e.method, scale_factor=g.scale_factor,
                                          scale_factor_expanded=g.uncertainty.expanded, bias_deg_h=g.bias_deg_h,
                                          bias_expanded_deg_h=g.bias_uncertainty.expanded * RAD_S_TO_DEG_H,
                                          single_position_scale_factor=g.single_position_scale_factor,
                                          n_positions=g.n_positions, sources=[src])
            else:
                c = validated(TiltCrossCheckResult, data, path)
                worst = max((abs(s.difference_rad) / s.expanded_rad for s in c.steps if s.expanded_rad > 0),
                            default=0.0)
                checks[c.gyro] = CrossCheck(gyro=c.gyro, accelerometer=c.accelerometer, method=c.method,
                                            n_steps=len(c.steps), n_flagged=c.n_flagged, worst=worst,
                                            mean_ratio=c.mean_ratio, verdict=c.verdict, sources=[src])
    if not (accel or matrices or biases or accel_biases or checks):
        return None
    return BeyondSection(horizontal_accelerometers=[accel[k] for k in sorted(accel)],
                         matrices=[matrices[k] for k in ("gyro", "accelerometer", "accelerometer (faces)")
                                   if k in matrices],
                         biases=[biases[k] for k in sorted(biases)],
                         accelerometer_biases=[accel_biases[k] for k in sorted(accel_biases)],
                         crosschecks=[checks[k] for k in sorted(checks)])
