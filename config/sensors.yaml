# The twenty IMU50 units of Murray-Bergquist et al. (2021), Sensors 21, 3732.
# Scale factors in counts per rad/s (HJ*, Table 2, tilt table) and counts per m/s^2 (HN*, Table 4,
# step table); 'nc' marks channels that were not connected. HNY was not calibrated in the paper
# (the units cannot lie on their side): it uses the nominal accelerometer scale factor.
model: IMU50
manufacturer: iXblue
nominal_gyro_scale_factor: 201000
nominal_accelerometer_scale_factor: 412000
# Limits every unit keeps (rectangular half-widths): a result from one orientation, which cannot
# separate the bias, carries the bias limits in its budget; the simulator draws each unit's constants
# within them where a unit below does not state its own. No IMU50 data sheet was at hand: these are
# the lab's assumed limits, chosen to hold the paper's one-orientation results (Tables 3 and 5 need
# 0.06 deg/h and 13.4 mg on 0083) and typical of a navigation-grade FOG triad beside a low-cost MEMS
# triad (whose zero-g offsets run to tens of mg).
datasheet:
  source: "lab's assumed limits for the IMU50 (no manufacturer's data sheet at hand)"
  gyro_bias: 0.1 deg/h              # turn-on value
  gyro_bias_drift: 0.03 deg/h/d     # its drift after power-up
  accelerometer_bias: 15 mg
  accelerometer_bias_drift: 0.1 mg/d
  gyro_misalignment: 1 mrad         # of each sensing axis towards each other axis of its triad
  accelerometer_misalignment: 2.5 mrad
  gyro_tempco: 20 ppm/K             # of the scale factor (Table 7 shows no trend over 14-56 C)
  accelerometer_tempco: 100 ppm/K
  # measuring ranges (peak): where the operating range diagram clips; assumed, as the limits above,
  # typical of a FOG/MEMS IMU for structural monitoring (the paper asks for rotations of the order of
  # rad/s); replace them with the data sheet's
  gyro_range: 500 deg/s
  accelerometer_range: 49 m/s^2             # 5 g
# The model's response as every certificate's StationXML states it. No IMU50 data sheet was at hand,
# so the lab assumes a response flat from DC to Nyquist: a sensor stage of the certified sensitivity
# without poles or zeros, then the digitiser at the rig file's imu sample_rate (the simulator has no
# filter either). With the data sheet, state its anti-alias filter, e.g. lowpass: {corner: 40 Hz, order: 4}
# (Butterworth); the sensor stage then carries its poles.
response:
  source: "the lab's assumption (no manufacturer's data sheet at hand)"
  sensitivity_frequency: 0.1 Hz    # inside the flat band of a DC-coupled sensor
  lowpass: null
sensors:
  - serial: "0024"
    channels:
      HJX: {scale_factor: 200721, std: 435, source: Table 2}
      HJY: {scale_factor: 200966, std: 301, source: Table 2}
      HJZ: {scale_factor: 200147, std: 428, source: Table 2}
      HNX: {scale_factor: 410806, std: 12414, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 407091, std: 14894, source: Table 4}
  - serial: "0025"
    channels:
      # Table 2: this FOG scatters ten times more than the others (STD 4,628); the simulator
      # draws its white noise that much larger
      HJX: {scale_factor: 200217, std: 4628, source: Table 2, noise_scale: 10}
      HJY: nc
      HJZ: {scale_factor: 200848, std: 312, source: Table 2}
      HNX: {scale_factor: 407031, std: 18567, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 406292, std: 18360, source: Table 4}
  - serial: "0034"
    channels:
      HJX: {scale_factor: 199494, std: 387, source: Table 2}
      HJY: {scale_factor: 200442, std: 476, source: Table 2}
      HJZ: {scale_factor: 200171, std: 483, source: Table 2}
      HNX: {scale_factor: 409195, std: 26559, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 416221, std: 16985, source: Table 4}
  - serial: "0063"
    channels:
      HJX: {scale_factor: 203097, std: 371, source: Table 2}
      HJY: {scale_factor: 203509, std: 362, source: Table 2}
      HJZ: {scale_factor: 203308, std: 415, source: Table 2}
      HNX: nc
      HNY: {source: nominal}
      HNZ: {scale_factor: 411635, std: 16505, source: Table 4}
  - serial: "0067"
    channels:
      HJX: {scale_factor: 203236, std: 333, source: Table 2}
      HJY: {scale_factor: 203915, std: 367, source: Table 2}
      HJZ: {scale_factor: 203835, std: 363, source: Table 2}
      HNX: {scale_factor: 412381, std: 16468, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 404720, std: 17392, source: Table 4}
  - serial: "0083"
    # The biases and drifts are what the paper's own one-orientation method needs to give its
    # Tables 3 and 5 from these scale factors (earth_reference.yaml, 2 x 59 h at heading 30 deg):
    # streams of 201,460 and 200,886 (all gyros) against the tilt table's 200,757, and 418,708 and
    # 418,762 (gravity) against the step table's 413,184. The discrepancy the paper reported is the
    # bias it could not separate: 0.06 deg/h along the earth rate, 13.4 mg on HNZ.
    channels:
      HJX: {scale_factor: 200689, std: 260, source: Table 2, bias: 0.0485 deg/h, bias_drift: -0.0101 deg/h/d}
      HJY: {scale_factor: 201082, std: 342, source: Table 2, bias: 0.0280 deg/h, bias_drift: -0.0058 deg/h/d}
      HJZ: {scale_factor: 200499, std: 262, source: Table 2, bias: 0.0625 deg/h, bias_drift: -0.0130 deg/h/d}
      HNX: {scale_factor: 411917, std: 17381, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 413184, std: 18087, source: Table 4, bias: 13.31 mg, bias_drift: 0.053 mg/d}
  - serial: "0102"
    channels:
      HJX: {scale_factor: 203186, std: 372, source: Table 2}
      HJY: {scale_factor: 203291, std: 526, source: Table 2}
      HJZ: {scale_factor: 203281, std: 425, source: Table 2}
      HNX: {scale_factor: 416146, std: 23759, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 412305, std: 21807, source: Table 4}
  - serial: "0110"
    channels:
      HJX: {scale_factor: 200747, std: 335, source: Table 2}
      HJY: {scale_factor: 201010, std: 430, source: Table 2}
      HJZ: {scale_factor: 201373, std: 221, source: Table 2}
      HNX: {scale_factor: 405746, std: 22610, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 409390, std: 17968, source: Table 4}
  - serial: "0150"
    channels:
      HJX: {scale_factor: 200972, std: 450, source: Table 2}
      HJY: {scale_factor: 201112, std: 285, source: Table 2}
      HJZ: {scale_factor: 201004, std: 313, source: Table 2}
      HNX: {scale_factor: 415073, std: 20759, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 415086, std: 15619, source: Table 4}
  - serial: "0170"
    channels:
      HJX: {scale_factor: 200221, std: 308, source: Table 2}
      HJY: {scale_factor: 200544, std: 232, source: Table 2}
      HJZ: {scale_factor: 200961, std: 312, source: Table 2}
      HNX: {scale_factor: 416082, std: 16076, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 413792, std: 19552, source: Table 4}
  - serial: "0173"
    channels:
      HJX: {scale_factor: 200653, std: 389, source: Table 2}
      HJY: {scale_factor: 201282, std: 456, source: Table 2}
      HJZ: {scale_factor: 200948, std: 332, source: Table 2}
      HNX: {scale_factor: 408875, std: 19687, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 416936, std: 23461, source: Table 4}
  - serial: "0215"
    channels:
      HJX: {scale_factor: 200968, std: 468, source: Table 2}
      HJY: nc
      HJZ: {scale_factor: 201126, std: 507, source: Table 2}
      HNX: nc
      HNY: {source: nominal}
      HNZ: {scale_factor: 409410, std: 23759, source: Table 4}
  - serial: "0285"
    channels:
      HJX: {scale_factor: 203263, std: 341, source: Table 2}
      HJY: {scale_factor: 203265, std: 389, source: Table 2}
      HJZ: {scale_factor: 202118, std: 261, source: Table 2}
      HNX: {scale_factor: 400483, std: 22446, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 422534, std: 19880, source: Table 4}
  - serial: "0293"
    channels:
      HJX: {scale_factor: 202397, std: 345, source: Table 2}
      HJY: {scale_factor: 202092, std: 265, source: Table 2}
      HJZ: {scale_factor: 201595, std: 341, source: Table 2}
      HNX: {scale_factor: 423882, std: 22223, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 415986, std: 15603, source: Table 4}
  - serial: "0320"
    channels:
      HJX: {scale_factor: 199464, std: 380, source: Table 2}
      HJY: {scale_factor: 200215, std: 348, source: Table 2}
      HJZ: {scale_factor: 199812, std: 359, source: Table 2}
      HNX: {scale_factor: 415662, std: 26309, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 414580, std: 32066, source: Table 4}
  - serial: "0337"
    channels:
      HJX: {scale_factor: 200083, std: 241, source: Table 2}
      HJY: {scale_factor: 200136, std: 620, source: Table 2}
      HJZ: {scale_factor: 200408, std: 307, source: Table 2}
      HNX: {scale_factor: 422381, std: 23806, source: Table 4}
      HNY: {source: nominal}
      HNZ: nc
  - serial: "0342"
    channels:
      HJX: {scale_factor: 201549, std: 251, source: Table 2}
      HJY: {scale_factor: 201954, std: 354, source: Table 2}
      HJZ: {scale_factor: 201915, std: 305, source: Table 2}
      HNX: {scale_factor: 414306, std: 31243, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 406266, std: 22794, source: Table 4}
  - serial: "0347"
    channels:
      HJX: {scale_factor: 201673, std: 347, source: Table 2}
      HJY: {scale_factor: 202045, std: 351, source: Table 2}
      HJZ: {scale_factor: 201436, std: 347, source: Table 2}
      HNX: {scale_factor: 411903, std: 17586, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 416931, std: 19749, source: Table 4}
  - serial: "0505"
    channels:
      HJX: {scale_factor: 201542, std: 472, source: Table 2}
      HJY: {scale_factor: 201663, std: 330, source: Table 2}
      HJZ: {scale_factor: 201618, std: 380, source: Table 2}
      HNX: {scale_factor: 407151, std: 15565, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 414869, std: 17211, source: Table 4}
  - serial: "0664"
    channels:
      HJX: {scale_factor: 200885, std: 395, source: Table 2}
      HJY: nc
      HJZ: {scale_factor: 200982, std: 442, source: Table 2}
      HNX: {scale_factor: 404975, std: 12553, source: Table 4}
      HNY: {source: nominal}
      HNZ: {scale_factor: 407266, std: 13235, source: Table 4}
