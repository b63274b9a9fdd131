"""The physical truth every simulator of the rig shares.

One ``World`` per simulated rig: the table's height over time and the tilt it gives, the earth's
rotation and gravity in the sensor frame, the chamber's thermal response to the heater lamps and
their controller, and the multimeter probe. The sensor itself (scale factors, noise) is modelled in
:mod:`drivers.sim.sensor_model`, which reads the environment from here.

All times are clock seconds (UNIX); the world integrates lazily up to the time it is asked about.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from drivers.clock import Clock
from drivers.sim.imperfections import RigImperfections
from drivers.sim.mount import Mount, Setup, placed, rolled

EARTH_RATE = 7.292115e-5  # rad/s


@dataclass
class SensorTruth:
    """The simulated unit: its true scale factors (counts per rad/s, counts per m/s²), dead channels and
    channels noisier than the model's default (white-noise multiplier per channel, 1 when absent).

    The simulators hold no unit tables of their own: whoever builds a simulated rig fills this in
    (the rig reads it from its sensor inventory)."""

    serial: str
    scale_factors: dict[str, float]
    connected: dict[str, bool]
    noise_scale: dict[str, float] = field(default_factory=dict)
    #: the unit's stated constants (rad/s or m/s², per channel) where the inventory gives them: turn-on
    #: bias, bias drift per second, scale-factor temperature coefficient (per K); the others are drawn
    #: within ``limits``
    bias: dict[str, float] = field(default_factory=dict)
    bias_drift: dict[str, float] = field(default_factory=dict)
    tempco: dict[str, float] = field(default_factory=dict)
    #: the model's data-sheet bounds the other units are drawn within (rectangular half-widths):
    #: gyro_bias (rad/s), gyro_bias_drift (rad/s per s), accelerometer_bias (m/s²),
    #: accelerometer_bias_drift (m/s² per s), gyro_misalignment, accelerometer_misalignment (rad),
    #: gyro_tempco, accelerometer_tempco (1/K)
    limits: dict[str, float] = field(default_factory=dict)


@dataclass
class _Move:
    """A raised-cosine move from z0 (at t0) to z1 (at t1); ``stop`` cuts it short where it is."""

    t0: float
    t1: float
    z0: float
    z1: float
    stop: float | None = None
    r0: float | None = None  # the real (mechanical) heights at its ends, where they differ from z0, z1
    r1: float | None = None

    @property
    def end(self) -> float:
        """When the table comes to rest."""
        return self.t1 if self.stop is None else self.stop

    def profile(self, t: np.ndarray) -> np.ndarray:
        """Height along the move at times within it."""
        s = (t - self.t0) / (self.t1 - self.t0)
        return self.z0 + (self.z1 - self.z0) * 0.5 * (1.0 - np.cos(np.pi * s))

    @property
    def z_end(self) -> float:
        """Where the table rests after the move."""
        return self.z1 if self.stop is None else float(self.profile(np.array([self.stop]))[0])

    def real(self) -> _Move:
        """The same move in real (mechanical) heights."""
        r0 = self.z0 if self.r0 is None else self.r0
        r1 = self.z1 if self.r1 is None else self.r1
        return _Move(self.t0, self.t1, r0, r1, self.stop)


@dataclass
class ControllerState:
    """The temperature controller's internal state (what its Modbus registers expose)."""

    setpoint_c: float = 15.0
    running: bool = False
    output_pct: float = 0.0
    probe_offset_c: float = 0.3  # its own probe sits a little closer to the lamps
    integral: float = 0.0


@dataclass
class ThermalParams:
    """First-order chamber heated by lamps, sensor lagging behind the chamber air."""

    ambient_c: float = 15.0
    full_power_rise_k: float = 55.0  # steady-state rise at 100 % output
    chamber_tau_s: float = 600.0
    sensor_tau_s: float = 900.0
    kp: float = 15.0  # % per K
    ki: float = 0.02  # % per K·s
    step_s: float = 1.0  # integration step


class World:
    """Shared physical state of the simulated rig."""

    def __init__(
        self,
        clock: Clock,
        truth: SensorTruth,
        *,
        latitude_deg: float = 48.1623,
        gravity: float = 9.80782,
        lever_factor: float = 1.0 / 3.0,
        bridge_length_mm: float = 405.0,
        table_speed_mm_s: float = 1.0,
        table_travel_mm: tuple[float, float] = (-10.0, 10.0),
        thermal: ThermalParams | None = None,
        probe_offset_c: float = -0.1,
        probe_noise_c: float = 0.02,
        seed: int = 0,
        imperfections: RigImperfections | None = None,
    ) -> None:
        self.clock = clock
        self.truth = truth
        self.imperfections = imperfections
        im = imperfections
        # the true rig: drawn within the rig file's tolerances where the rig gives them, else as stated
        self.latitude_deg = latitude_deg if im is None else im.latitude_deg
        self.gravity = gravity if im is None else im.gravity
        self.lever_factor = lever_factor if im is None else im.lever
        self.bridge_length_mm = bridge_length_mm if im is None else im.bridge_length_mm
        self.heading_offset_deg = 0.0 if im is None else im.heading_offset_deg
        self.time_base = 1.0 if im is None else im.time_base  # IMU oscillator: true / nominal rate
        self.table_speed_mm_s = table_speed_mm_s
        self.table_travel_mm = table_travel_mm
        self.mount = Mount()
        self.thermal = thermal or ThermalParams()
        self.controller = ControllerState(setpoint_c=self.thermal.ambient_c)
        self.probe_offset_c = probe_offset_c + (0.0 if im is None else im.probe_offset_c)
        self.probe_noise_c = probe_noise_c
        self.rng = np.random.default_rng(seed)
        self.table_homed = False
        self._moves: list[_Move] = []
        self._z_rest = 0.0
        self._real_rest = 0.0  # the real height after the last move (differs from the commanded one)
        t = clock.now()
        self._thermal_t = t
        self._chamber_c = self.thermal.ambient_c
        self._sensor_c = self.thermal.ambient_c
        self._lag_key: tuple[float, float, float] | None = None
        self._lag = (0.0, 0.0)

    # ---------------------------------------------------------------- table
    def table_move_to(self, z_mm: float, t: float | None = None, *, homing: bool = False) -> float:
        """Start a move to ``z_mm`` at time ``t`` (default now); returns its duration in seconds.

        Raises ``ValueError`` outside the travel limits. A move started while moving continues
        from the current height. The real stroke is the commanded one times the rig's stroke error
        plus a per-move variation (:mod:`drivers.sim.imperfections`); homing finds the real zero.
        """
        lo, hi = self.table_travel_mm
        if not lo <= z_mm <= hi:
            raise ValueError(f"target {z_mm} mm outside travel {lo}..{hi} mm")
        t = self.clock.now() if t is None else t
        z0 = float(self.table_z_mm(np.array([t]))[0])
        r0 = float(self.table_real_mm(np.array([t]))[0])
        self._truncate(t, z0)
        dz = abs(z_mm - z0)
        if dz == 0:
            return 0.0
        duration = max(0.3, dz / self.table_speed_mm_s)
        im = self.imperfections
        if homing or im is None:
            r1 = z_mm
        else:
            r1 = r0 + (z_mm - z0) * im.step_scale + im.step_error_mm()
        self._moves.append(_Move(t, t + duration, z0, z_mm, r0=r0, r1=r1))
        return duration

    def table_stop(self, t: float | None = None) -> None:
        """Stop the table where it is now."""
        t = self.clock.now() if t is None else t
        self._truncate(t, float(self.table_z_mm(np.array([t]))[0]))

    def table_home(self, t: float | None = None) -> float:
        """Move to 0 and mark the table homed; returns the move duration."""
        self.table_homed = True
        return self.table_move_to(0.0, t, homing=True)

    def _truncate(self, t: float, z_now: float) -> None:
        for m in self._moves:
            if m.t0 <= t < m.end:
                m.stop = t  # a move in progress is cut at t: from then on the table rests where it is
        self._moves = self._moves[-64:]  # old moves no longer matter once a later one has ended

    def table_busy(self, t: float | None = None) -> bool:
        """True while a move is in progress."""
        t = self.clock.now() if t is None else t
        return bool(self._moves) and self._moves[-1].end > t

    def table_moving(self, t_a: float, t_b: float) -> bool:
        """True if a move is in progress at some time in [t_a, t_b]."""
        return any(m.t0 <= t_b and m.end >= t_a and m.z1 != m.z0 for m in self._moves)

    def table_z_mm(self, t: np.ndarray) -> np.ndarray:
        """Table height (mm) at times ``t`` (vectorised), with a raised-cosine motion profile, as the
        controller knows it (its encoder: the commanded heights)."""
        return self._profile(t, real=False)

    def table_real_mm(self, t: np.ndarray) -> np.ndarray:
        """The table's real (mechanical) height (mm) at times ``t``: what tilts the bridge."""
        return self._profile(t, real=True)

    def _profile(self, t: np.ndarray, *, real: bool) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)
        if not self._moves:
            return np.full(t.shape, self._real_rest if real else self._z_rest)
        lo, hi = (float(t.min()), float(t.max())) if t.size else (0.0, 0.0)
        moves = [m.real() for m in self._moves] if real else self._moves
        # only the moves that overlap the times asked about, after the last one ended before them
        first = 0
        for i, m in enumerate(moves):
            if m.end <= lo:
                first = i
        m0 = moves[first]
        z = np.full(t.shape, m0.z_end if m0.end <= lo else m0.z0)
        for m in moves[first:]:
            if m.t0 > hi:
                break
            after = t >= m.end
            z[after] = m.z_end
            during = (t >= m.t0) & ~after
            if np.any(during):
                z[during] = m.profile(t[during])
        return z

    def table_position_um(self, t: float | None = None) -> int:
        """Current table position, whole micrometres (what the controller reports)."""
        t = self.clock.now() if t is None else t
        return int(round(float(self.table_z_mm(np.array([t]))[0]) * 1000.0))

    def place(self, pier: bool = False) -> None:
        """The operator has set the sensor down anew, on the pier by a heading or on the tilt bridge:
        this placement's levelling and its turn (from the heading, or from the tilt axis) are drawn
        within the rig file's tolerances (nothing changes on an exact rig)."""
        if self.imperfections is None:
            return
        lx, ly, yaw = self.imperfections.placement(pier)
        # one turn about the vertical: it turns the sensing axis from the tilt axis (the tilt leaks into
        # the next axis) and the heading from the one stated
        self.mount.level_x_rad, self.mount.level_y_rad, self.mount.misalignment_rad = lx, ly, yaw
        self.mount.yaw_rad = yaw

    # ---------------------------------------------------------------- geometry
    def tilt_rad(self, t: np.ndarray) -> np.ndarray:
        """Tilt angle of the sensor (rad) at times ``t``; zero in the ``vertical`` setup."""
        z = self.table_real_mm(t)
        if self.mount.setup in ("vertical", "pier"):
            return np.zeros_like(z)
        a = self.lever_factor if self.mount.setup == "tilt_lever" else 1.0
        return np.arcsin(a * z / self.bridge_length_mm)

    def vertical_axis_index(self) -> int:
        """Index (0 X, 2 Z) of the sensor axis that points up: X when the sensor stands on its side on the
        step table to calibrate HNX, else Z (level; the sensor's shape lets it stand on no other side)."""
        return 0 if self.mount.setup == "vertical" and self.mount.axis == "X" else 2

    def vertical_displacement_m(self, t: np.ndarray) -> np.ndarray:
        """Vertical displacement of the sensor (m): the table's height in the ``vertical`` setup."""
        if self.mount.setup != "vertical":
            return np.zeros(np.shape(t))
        return self.table_real_mm(t) * 1e-3

    def tilt_axis_vector(self) -> np.ndarray:
        """Unit vector (sensor frame X, Y, Z) of the tilt axis, including the misalignment."""
        idx = "XYZ".index(self.mount.axis)
        v = np.zeros(3)
        v[idx] = float(self.mount.sign)
        v[(idx + 1) % 3] = self.mount.misalignment_rad * self.mount.sign
        return v / math.hypot(1.0, self.mount.misalignment_rad)

    def earth_rate_sensor(self) -> np.ndarray:
        """Earth rotation (rad/s) along sensor X, Y, Z at the mount's heading, roll and levelling.

        Right-handed, Z up: X at heading ψ (clockwise from north), Y at ψ − 90°, so a level sensor
        with X north has Y west; the earth rate in north-east-up is (Ω cos φ, 0, Ω sin φ)."""
        phi = math.radians(self.latitude_deg)
        psi = math.radians(self.mount.heading_deg + self.heading_offset_deg) + self.mount.yaw_rad
        horizontal = EARTH_RATE * math.cos(phi)
        level = np.array([horizontal * math.cos(psi), horizontal * math.sin(psi), EARTH_RATE * math.sin(phi)])
        return self._placed(self._rolled(level[None, :]))[0]

    def _rolled(self, v: np.ndarray) -> np.ndarray:
        """:func:`drivers.sim.mount.rolled` by the current mount."""
        return rolled(self.mount, v)

    def _placed(self, v: np.ndarray) -> np.ndarray:
        """:func:`drivers.sim.mount.placed` by the current mount."""
        return placed(self.mount, v)

    def gravity_sensor(self, tilt: np.ndarray) -> np.ndarray:
        """Specific force of gravity (m/s², shape (n, 3)) on a sensor tilted by ``tilt`` rad about the tilt axis.

        A level sensor reads +g on Z. Right-handed: tilting by +θ about X raises Y, which then reads
        +g·sin θ; tilting by +θ about Y lowers X, which reads −g·sin θ.
        """
        tilt = np.asarray(tilt, dtype=np.float64)
        out = np.zeros((tilt.size, 3))
        if self.mount.setup == "vertical":  # standing on the step table: g along the axis that points up
            out[:, self.vertical_axis_index()] = self.gravity
            return out
        out[:, 2] = self.gravity * np.cos(tilt)
        axis = self.mount.axis
        if axis == "X":
            out[:, 1] = self.gravity * np.sin(tilt) * self.mount.sign
        elif axis == "Y":
            out[:, 0] = -self.gravity * np.sin(tilt) * self.mount.sign
        return self._placed(self._rolled(out))

    # ---------------------------------------------------------------- thermal
    def _advance_thermal(self, t: float) -> None:
        # one step per ThermalParams.step_s, in locals: a simulated day is 86,400 steps
        p = self.thermal
        c = self.controller
        now, chamber, sensor = self._thermal_t, self._chamber_c, self._sensor_c
        if now >= t:
            return
        step, kp, ki, ambient, rise = p.step_s, p.kp, p.ki, p.ambient_c, p.full_power_rise_k
        running, setpoint, offset = c.running, c.setpoint_c, c.probe_offset_c
        integral, output = c.integral, c.output_pct
        while now < t:
            dt = min(step, t - now)
            if running:
                err = setpoint - (chamber + offset)
                # anti-windup: integrate only while the output is not saturated
                out = kp * err + ki * integral
                if 0.0 < out < 100.0:
                    integral += err * dt
                output = float(min(100.0, max(0.0, kp * err + ki * integral)))
            else:
                output = 0.0
                integral = 0.0
            target = ambient + rise * output / 100.0
            a, b = self._lag_factors(dt)
            chamber += (target - chamber) * a
            sensor += (chamber - sensor) * b
            now += dt
        self._thermal_t, self._chamber_c, self._sensor_c = now, chamber, sensor
        c.integral, c.output_pct = integral, output

    def _lag_factors(self, dt: float) -> tuple[float, float]:
        """How far the chamber and the sensor close on their targets in ``dt`` seconds; the full step's
        factors are kept (a simulated day takes 86,400 steps, each a pair of exponentials)."""
        p = self.thermal
        key = (dt, p.chamber_tau_s, p.sensor_tau_s)
        if key != self._lag_key:
            factors = (1.0 - math.exp(-dt / p.chamber_tau_s), 1.0 - math.exp(-dt / p.sensor_tau_s))
            if dt != p.step_s:
                return factors
            self._lag_key, self._lag = key, factors
        return self._lag

    def chamber_c(self, t: float | None = None) -> float:
        """Chamber air temperature (°C)."""
        self._advance_thermal(self.clock.now() if t is None else t)
        return self._chamber_c

    def sensor_c(self, t: float | None = None) -> float:
        """Temperature of the sensor body (°C), lagging the chamber."""
        self._advance_thermal(self.clock.now() if t is None else t)
        return self._sensor_c

    def controller_pv_c(self, t: float | None = None) -> float:
        """What the controller's own probe reads (°C)."""
        return self.chamber_c(t) + self.controller.probe_offset_c

    def probe_c(self, t: float | None = None) -> float:
        """What the multimeter's temperature probe reads (°C): chamber + offset + noise."""
        return self.chamber_c(t) + self.probe_offset_c + float(self.rng.normal(0.0, self.probe_noise_c))

    def set_controller(self, *, setpoint_c: float | None = None, running: bool | None = None) -> None:
        """Change the controller's setpoint or run state (as its registers do), from now on."""
        self._advance_thermal(self.clock.now())
        if setpoint_c is not None:
            self.controller.setpoint_c = float(setpoint_c)
        if running is not None:
            self.controller.running = bool(running)


@dataclass
class FaultPlan:
    """Faults a simulator injects on demand (tests flip these at run time).

    Setting a field tells the simulators watching it (``watch``), so a link drops the moment a test
    asks and no simulator has to poll the flags on a timer.
    """

    drop_link: bool = False  # close the connection now and refuse new ones while set
    stall: bool = False  # keep the connection but send nothing
    corrupt_every: int = 0  # corrupt one byte in every N-th message/frame (0 = never)
    reply_delay_s: float = 0.0  # clock seconds before each reply
    modbus_exception: int = 0  # answer every request with this Modbus exception code (0 = never)
    extra: dict[str, float] = field(default_factory=dict)

    def watch(self, callback: Callable[[], object]) -> None:
        """Call ``callback()`` after every change of a field."""
        self.__dict__.setdefault("_watchers", []).append(callback)

    def __setattr__(self, name: str, value: object) -> None:
        object.__setattr__(self, name, value)
        for callback in self.__dict__.get("_watchers", ()):
            callback()


__all__ = ["EARTH_RATE", "ControllerState", "FaultPlan", "Mount", "SensorTruth", "Setup", "ThermalParams", "World"]
