"""The calibration certificate as one pydantic model: the single source of truth.

The JSON file is this model; the PDF (through the Typst template) and the StationXML are rendered from
it and from nothing else. Field names follow ISO/IEC 17025:2017 §7.8 where there is one.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field, computed_field

from analysis.scale_tempco import ScaleTempco
from analysis.uncertainty import UncertaintyBudget, round_result
from rig.result_text import ratio_text, significant, value_text

Verdict = Literal["pass", "marginal", "fail"]


class Laboratory(BaseModel):
    name: str  # the rig, as its rig file names it
    organisation: str | None = None  # the laboratory file's
    address: str | None = None
    accreditation: str | None = None  # None: not accredited
    site: str
    latitude_deg: float
    longitude_deg: float
    height_m: float
    simulated: bool


class Item(BaseModel):
    manufacturer: str
    model: str
    serial: str
    station: str  # SEED network.station.location of its recordings
    channels: list[str]  # connected
    not_connected: list[str]  # 'nc' channels, named
    condition: str
    customer: str | None = None  # the runs' `customer` parameter
    received: str | None = None  # the date the item was received (the runs' `received` parameter)


class Dates(BaseModel):
    calibration_start: str  # ISO 8601 UTC
    calibration_end: str
    issued: str  # date of issue (ISO date)


class ProcedureRun(BaseModel):
    run_id: str
    procedure: str
    title: str
    revision: str
    status: str
    parameters: dict[str, str]
    deviations: list[str]  # parameters that differ from the procedure's defaults
    sha256: str  # of procedure.yaml, the procedure as run


class ReferenceItem(BaseModel):
    name: str
    description: str
    serial: str
    certificate: str
    calibrated: str | None
    calibration_due: str
    uncertainty: str
    valid_at_calibration: bool  # due date not before the end of the calibration


class Environment(BaseModel):
    source: str  # which instrument
    n_readings: int
    mean: float | None
    minimum: float | None
    maximum: float | None
    unit: str = "°C"


class PositionValue(BaseModel):
    """One position (or one result file) that went into a combined value."""

    label: str
    scale_factor: float
    n: int
    std: float | None


class MethodResult(BaseModel):
    """A scale factor of one axis by one method, with its budget."""

    method: str  # "tilt table", "step table", "earth rotation (vertical)", "gravity"
    channel: str
    scale_factor: float
    expanded_uncertainty: float | None  # None: indicative (no uncertainty stated, no verdict)
    k: float | None
    unit: str
    result: str  # rounded "200410 ± 370"
    n: int  # steps or sections
    std: float | None
    positions: list[PositionValue] = []
    budget: UncertaintyBudget | None
    indicative: str | None = None  # why no uncertainty is stated (a bias neither separated nor bounded)
    notes: list[str] = []
    sources: list[str]  # run_id/results/name.json
    conditions: str = ""  # temperature at the sensor, excitation (ISO/IEC 17025 7.8.4.1 a)


class AxisResult(BaseModel):
    channel: str
    quantity: Literal["rotation rate", "acceleration"]
    input_units: str  # StationXML input units: rad/s or m/s**2
    primary: MethodResult
    secondary: MethodResult | None = None
    difference: float | None = None  # primary − secondary, in the unit
    difference_en: float | None = None  # difference / √(U₁² + U₂²)

    @computed_field  # type: ignore[prop-decorator]
    @property
    def difference_text(self) -> str | None:
        """``+120 (+0.31)``: Δ to the decimal place of the primary result, Δ/U_c to two decimals."""
        if self.difference is None:
            return None
        u = self.primary.expanded_uncertainty
        d = round_result(self.primary.scale_factor, u)[2] if u is not None else 0
        d = 0 if d >= 15 else d  # no usable U: whole counts
        text = f"{round(self.difference, d):+.{max(d, 0)}f}"
        return text + (f" ({ratio_text(self.difference_en)})" if self.difference_en is not None else "")


class NoiseFigure(BaseModel):
    """One self-noise figure in its display unit: an estimate with U (k = 2) and its 95 % interval, an
    upper bound, or (results analysed before the fit) a value read at a slope without uncertainty."""

    kind: Literal["estimate", "upper bound", "read off"]
    value: float  # the estimate, the bound, or the read-off
    expanded_uncertainty: float | None = None  # U = 2u (k = 2), estimates only
    lower: float | None = None  # 95 % interval of an estimate
    upper: float | None = None  # its upper end; for a bound, the bound
    tau_range: tuple[float, float] | None = None  # τ (s) that determine it

    @computed_field  # type: ignore[prop-decorator]
    @property
    def result(self) -> str:
        """``0.00206 ± 0.00010`` (the one rounding rule), ``< 0.14`` (a 95 % bound), ``0.00206`` (read off)."""
        if self.kind == "estimate" and self.expanded_uncertainty is not None:
            return value_text(self.value, self.expanded_uncertainty)
        if self.kind == "upper bound":
            return f"< {significant(self.value, 2)}"
        return significant(self.value, 3)


class NoiseValue(BaseModel):
    channel: str
    arw: NoiseFigure | None  # angle (velocity) random walk, display unit below
    arw_unit: str
    bias_instability: NoiseFigure | None
    bias_unit: str
    rrw: NoiseFigure | None
    rrw_unit: str
    # the paper's read-offs, for comparison: B = σ_min/0.664 at the ADEV minimum τ_min (s)
    read_off_arw: float | None = None
    read_off_bias_instability: float | None = None
    bias_instability_tau: float | None = None
    # where B comes from a longer quiet recording than the other figures (an earth stream): its result
    bias_instability_source: str | None = None
    bias_instability_samples: int | None = None
    n_samples: int
    segments: str
    # noise type of the first Allan section (shortest τ), e.g. "white noise (angle random walk)"
    short_tau_noise: str | None = None
    short_tau_range: tuple[float, float] | None = None  # τ range of that section, s


class Curve(BaseModel):
    """Arrays for one figure line (decimated)."""

    channel: str
    x: list[float]
    y: list[float]
    y2: list[float] | None = None  # e.g. MDEV beside ADEV
    lo: list[float] | None = None  # confidence interval of y (ADEV: 68 %)
    hi: list[float] | None = None
    unit: str


class TemperatureCurve(BaseModel):
    channel: str
    temperatures: list[float]
    band_centre: float
    median: list[float]  # √PSD at that band per recording
    slope: float | None
    unit: str


class OrdCurve(BaseModel):
    channel: str
    band_centres: list[float]
    noise_rms: list[float]
    clip_rms: float
    unit: str
    convention: str


class NoiseSection(BaseModel):
    values: list[NoiseValue] = []
    allan: list[Curve] = []
    psd: list[Curve] = []
    temperature: list[TemperatureCurve] = []
    ord: list[OrdCurve] = []
    # channel → S_inventory / S_certified: the noise analyses' units turned into the certified ones
    scaled_by: dict[str, float] = {}
    convention: str = ("IEEE Std 952 coefficients from a weighted least-squares fit of σ²(τ) = 3Q²/τ² + N²/τ + "
                       "(0.664·B)² + K²τ/3 + R²τ²/2 to the octave-spaced overlapping Allan variance, weights "
                       "from the EDF of each τ; value ± U (k = 2) and its 95 % interval; '<' an upper bound "
                       "(upper end of the 95 % interval) where the recording cannot resolve the term. Beside "
                       "them the read-offs of the paper: N at τ = 1 s on the τ^-1/2 line, B = σ_min/0.664 at "
                       "the ADEV minimum τ_min")


class ConformityItem(BaseModel):
    channel: str
    quantity: str
    value: float
    expanded_uncertainty: float | None
    unit: str
    lower: float | None
    upper: float | None
    guard_band: float
    verdict: Verdict
    bound: bool = False  # the value is a 95 % upper bound (a noise term the recording cannot resolve)

    @computed_field  # type: ignore[prop-decorator]
    @property
    def result(self) -> str:
        """The value as the results and noise tables print it (:func:`rig.result_text.value_text`);
        a bound to two significant digits, a read-off without U to three."""
        if self.bound:
            return f"< {significant(self.value, 2)}"
        return value_text(self.value, self.expanded_uncertainty, digits=3)

    @computed_field  # type: ignore[prop-decorator]
    @property
    def guard_band_text(self) -> str:
        return significant(self.guard_band, 2)


class PreviousCalibration(BaseModel):
    channel: str
    method: str
    certificate: str
    calibration_end: str
    scale_factor: float
    expanded_uncertainty: float
    drift: float  # this − previous
    drift_per_year: float | None
    drift_en: float | None  # drift / √(U₁² + U₂²)

    @computed_field  # type: ignore[prop-decorator]
    @property
    def result(self) -> str:
        return value_text(self.scale_factor, self.expanded_uncertainty)

    @computed_field  # type: ignore[prop-decorator]
    @property
    def drift_en_text(self) -> str | None:
        return None if self.drift_en is None else ratio_text(self.drift_en)


class DataFile(BaseModel):
    path: str  # run_id/data/...
    sha256: str
    bytes: int


class Signatory(BaseModel):
    role: str
    name: str = ""


class BeyondScale(BaseModel):
    """A scale factor the reference method does not give (HNX, HNY from the tilt steps)."""

    channel: str
    method: str  # names "beyond the reference method"
    scale_factor: float
    expanded_uncertainty: float
    unit: str
    result: str
    n: int
    budget: UncertaintyBudget
    sources: list[str]


class MisalignmentValue(BaseModel):
    row: str  # the sensing axis
    column: str  # the input axis it leans towards
    value_mrad: float
    expanded_mrad: float
    source: str


class SensitivityMatrix(BaseModel):
    triad: str  # gyro / accelerometer
    method: str
    channels: list[str]
    diagonal: dict[str, float]
    diagonal_sources: dict[str, str]
    misalignment: list[MisalignmentValue]
    sources: list[str]


class GyroBias(BaseModel):
    channel: str
    method: str
    scale_factor: float
    scale_factor_expanded: float
    bias_deg_h: float
    bias_expanded_deg_h: float
    single_position_scale_factor: float  # the paper's one-orientation value, bias left in
    n_positions: int
    sources: list[str]


class AccelBias(BaseModel):
    channel: str
    method: str
    scale_factor: float
    scale_factor_expanded: float
    bias_mg: float
    bias_expanded_mg: float
    n_positions: int
    sources: list[str]


class CrossCheck(BaseModel):
    gyro: str
    accelerometer: str
    method: str
    n_steps: int
    n_flagged: int
    worst: float  # max |d| / U over the steps
    mean_ratio: float
    verdict: str
    sources: list[str]


class BeyondSection(BaseModel):
    """Results beyond the reference method (methods the paper does not use), each with its method named so."""

    statement: str = ("Beyond the reference method: these results come from the same recordings (and one "
                      "multi-position earth recording) by methods the reference method (the paper) does not use; "
                      "they are reported for information and do not enter the conformity statement.")
    horizontal_accelerometers: list[BeyondScale] = []
    matrices: list[SensitivityMatrix] = []
    biases: list[GyroBias] = []
    accelerometer_biases: list[AccelBias] = []
    crosschecks: list[CrossCheck] = []


class ChannelMetadata(BaseModel):
    """One connected channel as the certificate's StationXML states it."""

    channel: str
    quantity: Literal["rotation rate", "acceleration"]
    input_units: Literal["rad/s", "m/s**2"]
    sensitivity: float  # counts per input unit
    sensitivity_frequency: float  # Hz
    calibrated: bool  # False: the inventory's value, no method of these runs calibrated the channel
    sensitivity_note: str  # where the sensitivity comes from
    sample_rate: float  # Hz, the rig file's IMU sample rate
    lowpass_corner: float | None = None  # Hz: a Butterworth low-pass of the model's response
    lowpass_order: int | None = None
    response_note: str
    azimuth: float | None  # degrees clockwise from north (None: not stated)
    dip: float | None  # degrees down from the horizontal (None: not stated)
    orientation_note: str  # which mounting, and the convention


class Certificate(BaseModel):
    """One calibration certificate of one sensor."""

    schema_version: int = 2  # 2: channel_metadata (the StationXML's channels)
    title: str = "Calibration Certificate"
    number: str
    # "PROVISIONAL — run … not complete": made with a run still running or interrupted (shown on every page)
    provisional: str | None = None
    # the certificate made before from exactly the same runs: this one re-issues it (no new calibration)
    reissue_of: str | None = None
    laboratory: Laboratory
    item: Item
    dates: Dates
    procedures: list[ProcedureRun]
    references: list[ReferenceItem]
    environment: Environment
    results: list[AxisResult]
    other_results: list[MethodResult] = []  # not per axis (e.g. earth rotation, horizontal)
    tempcos: list[ScaleTempco] = []  # scale factor against temperature (the sweep)
    not_calibrated: list[str] = []  # connected channels without a scale factor in these runs
    noise: NoiseSection
    limits_file: str
    limits_sha256: str
    decision_rule: str
    conformity: list[ConformityItem]
    previous: list[PreviousCalibration]
    traceability: str
    uncertainty_statement: str
    statements: list[str]
    software: dict[str, str]
    data_files: list[DataFile]
    beyond: BeyondSection | None = None
    channel_metadata: list[ChannelMetadata] = []  # every connected channel, as the StationXML states it
    signatories: list[Signatory] = Field(default_factory=lambda: [Signatory(role="Calibrated by"),
                                                                   Signatory(role="Authorised signatory")])
