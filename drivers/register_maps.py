"""Register maps of Modbus temperature controllers, as data.

A :class:`ControllerProfile` says, for each role (``pv``, ``setpoint``, ...), which register holds
it, which function code reads it (3 holding, 4 input), how it is scaled (x10 for 0.1 °C display
resolution) and whether it may be written; plus the values that mean run and stop. The driver and
the simulator both read these profiles, so supporting another controller is a new entry here, not
new code. Entries marked [unverified] come from memory of the vendor manuals: check them on the
real unit before relying on them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from drivers.transport import SerialSettings

# The roles a profile may map to registers:
#   "pv" -- process value (°C), read-only
#   "setpoint" -- target setpoint (°C)
#   "output" -- heater output (%)
#   "working_output" -- output in force (%), set by hand in manual mode
#   "working_setpoint" -- setpoint in force, after ramping (°C)
#   "run" -- run/stop (or operation command) register
#   "sp_rate" -- setpoint rate limit (K/min, 0 = off)
#   "alarm1" -- alarm 1 threshold (°C), high alarm in our simulator
#   "alarm2" -- alarm 2 threshold (°C), low alarm in our simulator
#   "alarm_status" -- bit 0 alarm 1 active, bit 1 alarm 2 active (our own register)
#   "auto_manual" -- 0 auto, 1 manual
#   "error" -- PV - working SP (°C)
#   "status" -- status word (Omron)


@dataclass(frozen=True)
class RegisterSpec:
    """One register: address as sent in the request (0-based), function code, scaling, access."""

    address: int
    function: Literal[3, 4] = 3
    scale: float = 10.0  # raw = value * scale
    signed: bool = True
    writable: bool = False
    readable: bool = True  # False for write-only command registers

    def decode(self, raw: int) -> float:
        """Register value (0..65535) to engineering units."""
        raw &= 0xFFFF
        if self.signed and raw >= 0x8000:
            raw -= 0x10000
        return raw / self.scale

    def encode(self, value: float) -> int:
        """Engineering units to a register value; ``ValueError`` if it does not fit 16 bits."""
        raw = int(round(value * self.scale))
        lo, hi = (-0x8000, 0x7FFF) if self.signed else (0, 0xFFFF)
        if not lo <= raw <= hi:
            raise ValueError(f"{value} does not fit register {self.address} (scale {self.scale})")
        return raw & 0xFFFF


@dataclass(frozen=True)
class ControllerProfile:
    """Everything the driver and the simulator need to know about one controller model."""

    name: str
    description: str
    registers: dict[str, RegisterSpec]
    run_value: int  # written to ``run`` to start regulating
    stop_value: int  # written to ``run`` for the safe state (heater off)
    running_values: tuple[int, ...]  # values of ``run`` that mean regulating
    serial: SerialSettings = field(default_factory=lambda: SerialSettings(baudrate=9600))
    # Some controllers refuse writes until "communications writing" is switched on: (address, value).
    write_enable: tuple[int, int] | None = None
    # Where ``run`` cannot be read back: bit of ``status`` that is set while stopped.
    status_stop_bit: int | None = None
    # Modbus function codes the controller serves (None: every code the simulator knows); others are
    # answered with exception 1 (illegal function).
    function_codes: tuple[int, ...] | None = None
    # True where FC4 (read input registers) reads the same parameter table as FC3 (read holding).
    fc4_reads_holding: bool = False

    def reg(self, role: str) -> RegisterSpec:
        """The register for ``role``; ``KeyError`` naming the profile if it has none."""
        try:
            return self.registers[role]
        except KeyError:
            raise KeyError(f"controller profile {self.name!r} has no {role!r} register") from None

    def has(self, role: str) -> bool:
        return role in self.registers


EUROTHERM_3200 = ControllerProfile(
    name="eurotherm3200",
    description="Eurotherm 3200 series, 2000-series comms map (PV HR1, SP HR2, OP HR3, WSP HR5, run HR23)",
    registers={
        "pv": RegisterSpec(1, writable=False),
        "setpoint": RegisterSpec(2, writable=True),
        "output": RegisterSpec(3, writable=False),
        "working_output": RegisterSpec(4, writable=False),  # writable in manual, which we do not simulate
        "working_setpoint": RegisterSpec(5, writable=False),
        "alarm1": RegisterSpec(13, writable=True),  # [unverified] address on the 3200 (3500: 10241)
        "alarm2": RegisterSpec(14, writable=True),  # [unverified]
        # programmer status: 0 reset, 1 run, 2 hold, 3 end; our simulator regulates only in run
        "run": RegisterSpec(23, scale=1, signed=False, writable=True),
        "sp_rate": RegisterSpec(35, signed=False, writable=True),
        "error": RegisterSpec(39, writable=False),
        "alarm_status": RegisterSpec(75, scale=1, signed=False, writable=False),  # our own choice
        "auto_manual": RegisterSpec(273, scale=1, signed=False, writable=True),
    },
    run_value=1,
    stop_value=0,
    running_values=(1,),
    serial=SerialSettings(baudrate=9600, bytesize=8, parity="N", stopbits=1),
    # 3200 Series engineering manual, Modbus section [from memory of the manual; check on the unit]:
    # function codes 3 and 4 both "read n words" of the one parameter table, 6 writes a word, 16 writes
    # n words, 8 is the diagnostic loopback (sub-function 0, the query echoed); nothing else is served.
    function_codes=(3, 4, 6, 8, 16),
    fc4_reads_holding=True,
)

OMRON_E5CC = ControllerProfile(
    name="omron_e5cc",
    description="Omron E5CC (E5_C family), 2-byte mode: PV 0x2000, status 0x2001, SP 0x2103",
    registers={
        "pv": RegisterSpec(0x2000, writable=False),
        "status": RegisterSpec(0x2001, scale=1, signed=False, writable=False),
        "output": RegisterSpec(0x2005, writable=False),  # [unverified] heating MV monitor
        "setpoint": RegisterSpec(0x2103, writable=True),
        # operation command: value = command << 8 | info [unverified, H175 manual]
        "run": RegisterSpec(0x0000, scale=1, signed=False, writable=True, readable=False),
    },
    run_value=0x0100,
    stop_value=0x0101,
    running_values=(0x0100,),
    serial=SerialSettings(baudrate=9600, bytesize=8, parity="E", stopbits=1),
    write_enable=(0x0000, 0x0001),  # "communications writing ON"
    status_stop_bit=8,  # [unverified] our simulator's choice
)

AUTONICS_TK = ControllerProfile(
    name="autonics_tk",
    description="Autonics TK4 series: PV input register 0x03E8 (FC04), SV 0x0000, RUN/STOP 0x0032",
    registers={
        "pv": RegisterSpec(0x03E8, function=4, writable=False),
        "output": RegisterSpec(0x03EC, function=4, writable=False),  # [unverified] heating MV
        "setpoint": RegisterSpec(0x0000, writable=True),
        "auto_manual": RegisterSpec(0x0003, scale=1, signed=False, writable=True),
        "run": RegisterSpec(0x0032, scale=1, signed=False, writable=True),  # 0 RUN, 1 STOP
    },
    run_value=0,
    stop_value=1,
    running_values=(0,),
    serial=SerialSettings(baudrate=9600, bytesize=8, parity="N", stopbits=1),
)

PROFILES: dict[str, ControllerProfile] = {p.name: p for p in (EUROTHERM_3200, OMRON_E5CC, AUTONICS_TK)}


def load_profile(profile: str | ControllerProfile) -> ControllerProfile:
    """A profile by name (``eurotherm3200``, ``omron_e5cc``, ``autonics_tk``), or the profile itself."""
    if isinstance(profile, ControllerProfile):
        return profile
    try:
        return PROFILES[profile]
    except KeyError:
        raise KeyError(
            f"unknown controller profile {profile!r}; known: {', '.join(sorted(PROFILES))}"
        ) from None
