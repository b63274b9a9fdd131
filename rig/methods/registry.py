"""The registry of analysis methods: one line per method.

Adding a method is its module (a runner taking a :class:`rig.engine.method_call.MethodCall`, and its
result model) and one line here. The procedure schema accepts its name, the engine runs it in an
``analyze`` step, ``rig analyze`` gets a subcommand for it, and the certificate takes what
``certificate`` says it contributes.
"""

from __future__ import annotations

from drivers.base import ACCEL_CHANNELS as ACCELS
from drivers.base import CHANNELS
from drivers.base import GYRO_CHANNELS as GYROS
from rig.methods.spec import CertificatePart, MethodSpec

#: the self-noise recordings at the lab's ambient temperature, most preferred first: the campaign's own
#: (``self_noise.yaml``'s default label) and the temperature sweep's baseline before the lamps go on
AMBIENT_PATTERNS = ("noise/ambient", "noise/baseline")
#: A campaign holds self-noise at nine temperatures (15-50 °C) and the noise changes with temperature
#: (that is what the sweep measures), so the one-recording analyses take the ambient recording first
_SELF_NOISE = (*AMBIENT_PATTERNS, "noise/*")

_STEPS = "rig.engine.analysis_steps"
_BEYOND = "rig.engine.analysis_beyond"
_JOBS = "rig.engine.channel_jobs"
_P = "rig.methods.parameters"
_SCALE = CertificatePart(scale_factor=True)
_NOISE = CertificatePart(noise=True)
_BEYOND_PART = CertificatePart(beyond=True)

_ALL: tuple[MethodSpec, ...] = (
    MethodSpec("tilt", "FOG scale factor from tilt-table steps (counts per rad/s)", runner=f"{_STEPS}:tilt",
               result="analysis.results:StepCalibrationResult", patterns=("tilt/{channel}/*",), channels=GYROS,
               channels_what="a gyro channel", default_channel="HJY", parameters=f"{_P}:TiltParameters",
               certificate=_SCALE),
    MethodSpec("step", "accelerometer scale factor from step-table steps (counts per m/s²)", runner=f"{_STEPS}:step",
               result="analysis.results:StepCalibrationResult", patterns=("step/{channel}/*",), channels=ACCELS,
               channels_what="an accelerometer channel", default_channel="HNZ", parameters=f"{_P}:StepParameters",
               certificate=_SCALE),
    MethodSpec("earth-rotation", "FOG scale factors against the earth's rotation", runner=f"{_STEPS}:earth_rotation",
               result="analysis.results:EarthRotationResult", patterns=("earth/*",),
               certificate=CertificatePart(scale_factor=True, earth_reference=True)),
    MethodSpec("gravity", "vertical accelerometer scale factor against local gravity", runner=f"{_STEPS}:gravity",
               result="analysis.results:GravityResult", patterns=("gravity/*", "earth/*"), channels=ACCELS,
               channels_what="an accelerometer channel", default_channel="HNZ",
               certificate=CertificatePart(scale_factor=True, earth_reference=True)),
    MethodSpec("allan", "overlapping/modified Allan deviation, noise types, IEEE 952 terms", runner=f"{_STEPS}:noise",
               result="analysis.self_noise:AllanAnalysis", patterns=_SELF_NOISE, channels=CHANNELS,
               parameters=f"{_P}:RecordingParameters", one_recording=True, channel_job=f"{_JOBS}:allan",
               certificate=_NOISE),
    MethodSpec("psd", "Welch PSD with peaks and the ramp-peak comb", runner=f"{_STEPS}:noise",
               result="analysis.self_noise:PsdAnalysis", patterns=_SELF_NOISE, channels=CHANNELS,
               parameters=f"{_P}:RecordingParameters", one_recording=True, channel_job=f"{_JOBS}:psd",
               certificate=_NOISE),
    MethodSpec("temperature", "self-noise per half-octave against temperature", runner=f"{_STEPS}:noise",
               result="analysis.temperature_dependence:TemperatureDependence", patterns=("noise/*",),
               channels=CHANNELS, channel_job=f"{_JOBS}:temperature", certificate=_NOISE),
    MethodSpec("ord", "operating range diagram (Evans et al. 2010)", runner=f"{_STEPS}:noise",
               result="analysis.ord:OperatingRange", patterns=_SELF_NOISE, channels=CHANNELS,
               parameters=f"{_P}:RecordingParameters", one_recording=True, channel_job=f"{_JOBS}:operating_range",
               certificate=_NOISE),
    MethodSpec("accelerometer-tilt", "HNX or HNY scale factor from the tilt steps of the perpendicular gyro's run",
               runner=f"{_BEYOND}:accelerometer_tilt", result="analysis.cross_axis:AccelTiltResult",
               patterns=("tilt/{channel}/*",), channels=("HNX", "HNY"),
               channels_what="a horizontal accelerometer channel", default_channel="HNX",
               segment_channel={"HNX": "HJY", "HNY": "HJX"}, certificate=_BEYOND_PART),
    MethodSpec("tilt-crosscheck", "per tilt step, the gyro angle against asin(da/g)",
               runner=f"{_BEYOND}:tilt_crosscheck", result="analysis.tilt_crosscheck:TiltCrossCheckResult",
               patterns=("tilt/{channel}/*",), channels=("HJX", "HJY"), channels_what="a horizontal gyro channel",
               default_channel="HJY", certificate=_BEYOND_PART),
    MethodSpec("cross-axis", "gyro and accelerometer sensitivity matrices from the tilt and HNZ step runs",
               runner=f"{_BEYOND}:cross_axis", result="analysis.cross_axis:CrossAxisResult", patterns=("tilt/*",),
               certificate=_BEYOND_PART),
    MethodSpec("earth-multiposition", "each gyro's scale factor and bias from several orientations",
               runner=f"{_BEYOND}:earth_multiposition", result="analysis.earth_multiposition:EarthMultipositionResult",
               patterns=("earth-mp/*",), certificate=CertificatePart(
                   scale_factor=True, orientations="multi-position (earth rate)", beyond=True)),
    MethodSpec("gravity-multiposition", "each accelerometer's scale factor, bias and misalignment from several faces",
               runner=f"{_BEYOND}:gravity_multiposition",
               result="analysis.gravity_multiposition:GravityMultipositionResult", patterns=("earth-mp/*",),
               certificate=CertificatePart(scale_factor=True, orientations="multi-position (gravity)", beyond=True)),
)

#: every analysis method by name, in the order the command line and the messages list them
METHODS: dict[str, MethodSpec] = {m.name: m for m in _ALL}

#: the step method that is not an analysis: it issues the run's certificate (as ``rig certificate``)
CERTIFICATE_STEP = "certificate"


def method(name: str) -> MethodSpec:
    """The method called ``name`` (KeyError naming the methods when there is none)."""
    try:
        return METHODS[name]
    except KeyError:
        raise KeyError(f"unknown analysis method {name!r} (methods: {', '.join(METHODS)})") from None


def contributing(part: str) -> tuple[str, ...]:
    """The methods whose :class:`CertificatePart` sets ``part`` (``scale_factor``, ``noise``, ...)."""
    return tuple(m.name for m in METHODS.values() if getattr(m.certificate, part))


def orientation_names() -> dict[str, str]:
    """The methods that separate the bias by several orientations, and the name the results table gives them."""
    return {m.name: m.certificate.orientations for m in METHODS.values() if m.certificate.orientations}
