# The same rig as config/rig.yaml, on the built-in wire-level simulators (`rig sim`, `rig run --sim`).
# URLs of the form socket://127.0.0.1:0 are filled in with the ports the simulators listen on.
name: FFB tilt/step rig (simulated)
simulated: true
site:
  name: LMU Geophysical Observatory, Fürstenfeldbruck (basement test platform)
  latitude_deg: 48.1623
  longitude_deg: 11.2751
  height_m: 521
  gravity: 9.80782 m/s^2
  gravity_source: EGM2008 12th-order model, Munich, 521 m (paper ref. 32)
  gravity_uncertainty: 0.00005 m/s^2   # rectangular half-width
  ambient: 15 degC
  # rectangular half-widths of what the earth references rely on
  latitude_tolerance: 0.01 deg         # surveyed site coordinates
  heading_tolerance: 0.5 deg           # the pier's heading mark
  levelling_tolerance: 0.1 deg         # the sensor set level on the pier with a spirit level
  placement_tolerance: 0.5 deg         # the sensor placed by hand against the pier's lines, by heading

# Each tolerance is a rectangular half-width (the step repeatability a standard deviation); `sources`
# says where each comes from, and the budgets quote it. The simulated rig draws the true values within
# them (README, "The simulated rig's imperfections").
geometry:
  lever_factor: 0.3333333333
  lever_factor_tolerance: 0.0002
  bridge_length: 405 mm
  bridge_length_tolerance: 0.5 mm
  tilt_step: 1 mm
  gauge_tolerance: 0.0005 mm
  step_repeatability: 0.0005 mm
  accelerometer_step: 0.662 mm
  alignment_tolerance: 0.1 mrad
  temperature_setup:
    description: bridge placed directly on the step table, under the insulating cover
    lever_factor: 1.0                  # exact: the bridge rests on the table itself (section 2.4)
  sources:
    lever_factor: "bridge seat on the rolling lever, measured with a calliper: 1/3 ± 0.0002 (0.06 %)"
    bridge_length: "steel rule, 405 ± 0.5 mm (the bridge has no calibration certificate)"
    tilt_step: "CT-EW1 gauges (reference table_gauge), 1 ± 0.0005 mm per stroke (paper section 2.1)"
    step_repeatability: >-
      the stroke's variation from step to step, σ 0.5 µm: random, so in the Type A of the steps. The
      paper's gauge readings vary by up to 0.02 mm (section 2.1), but its Table 2 (0.13-0.31 % per step,
      noise included) bounds the table's own variation near 0.1 % of the stroke: the 0.02 mm is the
      reading, not the table
    alignment: "sensor set against the bridge's machined fence: its axes within ±0.1 mrad of the tilt axis"

instruments:
  imu:
    kind: imu
    driver: ixblue_imu50
    model: iXblue IMU50
    url: socket://127.0.0.1:0
    serial: {baudrate: 921600, bytesize: 8, parity: N, stopbits: 1}
    sample_rate: 100 Hz
    # the simulated USB-serial adapter hands frames over in bursts of up to timeout / 2.5 = 10 s of
    # simulated time (drivers/sim/imu_sim.py; 0.25 s of real time when a run is watched at --speed N),
    # which is what lets a simulated day run in seconds; the read timeout and the stall interlock allow 25 s
    timeout: 25 s
  table:
    kind: step_table
    driver: zaber_ascii
    model: Lennartz CT-EW1 behind the Zaber-ASCII adaptor
    url: socket://127.0.0.1:0
    serial: {baudrate: 115200, bytesize: 8, parity: N, stopbits: 1}
    device: 1
    axis: 1
    speed: 1 mm/s
    timeout: 2 s
  temperature:
    kind: temperature_controller
    driver: modbus_rtu
    model: Eurotherm 3216 (heat lamps)
    url: socket://127.0.0.1:0
    serial: {baudrate: 9600, bytesize: 8, parity: N, stopbits: 1}
    modbus: {device_id: 1, timeout: 1 s, retries: 2}
    profile: eurotherm3200
    time_constant: 10 min
  multimeter:
    kind: thermometer
    driver: metrahit
    model: Gossen Metrawatt METRAHIT 29S with temperature probe
    url: socket://127.0.0.1:0
    serial: {baudrate: 9600, bytesize: 6, parity: N, stopbits: 1, dtr: true, rts: true}
    codec: send_mode
    # the simulated meter sends every min(reading_interval, timeout / 2.5) = 10 s (rig/sim_rig.py): one
    # message per reading the engine takes, not ten (each costs a wake-up of the simulated rig)
    timeout: 25 s

references:
  multimeter:
    description: METRAHIT thermometer with Pt100 probe
    serial: MH29S-4471
    certificate: DAkkS-K-15021-2026-0117
    calibrated: 2026-03-02
    calibration_due: 2027-03-02
    uncertainty: 0.2 K (k=2)
  table_gauge:
    description: CT-EW1 micrometer gauges (1 mm ± 0.0005 mm)
    serial: CT-EW1-0212
    certificate: LE-2026-0420
    calibrated: 2026-04-20
    calibration_due: 2027-04-20
    uncertainty: 0.0005 mm (rectangular)
  time_base:
    description: IMU50 internal oscillator against the observatory GNSS clock
    certificate: FFB-TB-2026-09
    calibrated: 2026-09-15
    calibration_due: 2027-09-15
    uncertainty: 20 ppm (rectangular)

safety:
  max_chamber_temperature: 58 degC   # heat lamps melt cables above this
  min_chamber_temperature: 5 degC
  max_disagreement: 3 K              # controller probe vs multimeter probe
  table_travel_min: -10 mm
  table_travel_max: 10 mm
  imu_stall_timeout: 25 s             # 2 s on the real rig; see the IMU's timeout above
  over_temperature: {reaction: abort}
  disagreement: {reaction: pause}
  imu_stall: {reaction: abort}
  instrument_lost: {reaction: pause}
  # a run does not start with less free space than this for its runs directory, and pauses when it
  # gets there (a day of recording takes about 60 MB);
  # a full disk ends a run 'failed', with the rig safe
  min_free_disk: 20 MB
  disk_space: {reaction: pause}

recording:
  network: XX
  location: "00"
  # 5 min chunks, not 10 s: writing a chunk costs ObsPy 0.2-0.3 ms per channel whatever its length
  # (1 ms through Trace.write): 10 s chunks cost a simulated day some 16 s more CPU than these. Between
  # chunks every batch of frames goes raw to data/.tail (about 0.1 ms a batch), and `rig resume` writes
  # it into the archive: a kill loses only the frames the simulated adapter had not yet handed over
  # (its bursts are 10 s apart)
  chunk: 300 s
  tail: 1 s
  reading_interval: 10 s
  # A simulated run repeats to the bit from its seed, so it need not survive a power cut: no fsync
  # (4 ms per call on a laptop disk, minutes per simulated day). A killed process still loses
  # nothing written: the data are in the page cache.
  fsync: false

# procedures anywhere may include the lab's procedure library (besides files under their own folder)
include_path: [../procedures]
