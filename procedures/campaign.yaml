# The paper's calibration campaign for one sensor (sections 2 and 3), ending in its certificate:
#   1. self-noise at the basement temperature (2.3, 3.2): Allan deviation, PSD, operating range;
#   2. the FOG tilt table, 16 steps in both positions, for each of HJX, HJY, HJZ (2.1, 3.1.1);
#   3. the accelerometer step table, 18 steps of 0.662 mm in both positions, HNX and HNZ (2.2, 3.1.2);
#   4. the earth-rotation and gravity reference, two quiet streams (2.1, 2.2, Tables 3 and 5);
#   5. beyond the paper: the sensor on each of its six faces on the pier (end of 3.1.2), giving every
#      accelerometer (HNY too) and every gyro its scale factor and bias, and the misalignment;
#   6. the temperature sweep to 50 C: 1 h soak, 55 min self-noise, 16 HJY tilt steps each (2.4, 3.3);
#   7. the certificate (scale factors with U, biases, noise, temperature dependence, conformity).
# The numbers of steps, positions and temperatures are the paper's. One duration is shorter, so that
# the whole campaign runs in minutes on the simulated rig: each earth-reference stream lasts 6 h instead
# of about 59 h (2 x 6 h instead of about 5 days); --set earth=59h gives the paper's.
# See the README, "The calibration campaign".
procedure: campaign
title: Calibration campaign of one IMU50 (paper, sections 2-3), with certificate
revision: 1
parameters:
  noise: {type: duration, default: 1 h, help: basement self-noise recording}
  tilt_steps: {type: int, default: 16, min: 2, help: tilt-table steps per position and gyro axis}
  accel_steps: {type: int, default: 18, min: 2, help: step-table steps per position and accelerometer axis}
  earth: {type: duration, default: 6 h, reference: 59 h, help: "each of the two earth-reference streams (paper: about 59 h)"}
  faces: {type: duration, default: 30 min, help: "quiet recording on each of the six faces (beyond the paper)"}
  temperatures: {type: "list[temperature]", default: [20 degC, 25 degC, 30 degC, 35 degC, 40 degC, 45 degC, 50 degC], help: "sweep setpoints above the ~15 C baseline (paper: 14-50 C)"}
  soak: {type: duration, default: 1 h, help: heating time at each sweep setpoint}
  sweep_noise: {type: duration, default: 55 min, help: self-noise recording at each sweep temperature}
  customer: {type: str, default: "", help: "the customer the certificate names (empty: none stated)"}
  received: {type: str, default: "", help: "the date the item was received, YYYY-MM-DD (empty: not stated)"}
requires: [imu, table, temperature, multimeter]
steps:
  - include: {file: self_noise.yaml, with: {duration: "{noise}", label: ambient}}
  - for_each:
      var: axis
      values: [HJX, HJY, HJZ]
      type: channel
      steps:
        - include: {file: fog_tilt_table.yaml, with: {axis: "{axis}", steps: "{tilt_steps}"}}
  - include: {file: accel_step_table.yaml, with: {steps: "{accel_steps}"}}
  # beyond the paper, from the same tilt and step runs: HNX and HNY from the tilt steps of the
  # perpendicular gyro, and both triads' sensitivity matrices
  - analyze: {method: accelerometer-tilt, channel: HNX, segments: "tilt/HJY/*", name: accelerometer-tilt-HNX}
  - analyze: {method: accelerometer-tilt, channel: HNY, segments: "tilt/HJX/*", name: accelerometer-tilt-HNY}
  - analyze: {method: cross-axis, segments: "tilt/*", name: cross-axis}
  - include: {file: earth_reference.yaml, with: {duration: "{earth}"}}
  - include: {file: multiposition.yaml, with: {duration: "{faces}"}}
  - include: {file: temperature_sweep.yaml, with: {temperatures: "{temperatures}", soak: "{soak}", noise: "{sweep_noise}"}}
  - analyze: {method: certificate}
