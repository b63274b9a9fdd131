# A short calibration campaign that ends in a certificate: tilt-table scale factor of the vertical gyro
# HJZ in both positions, an earth-rotation and gravity reference recording, self-noise at the basement
# temperature and after a heat soak (noise against temperature, operating range diagram), and the
# certificate of the sensor. Made for the simulated rig; on the real rig, lengthen the recordings.
procedure: certificate_campaign
title: Short calibration campaign with certificate
revision: 1
parameters:
  axis: {type: channel, default: HJZ, choices: [HJX, HJY, HJZ], help: gyro axis on the tilt table}
  steps: {type: int, default: 6, min: 2, reference: 16, help: tilt steps per position}
  earth: {type: duration, default: 20 min, reference: 59 h, help: earth-rotation and gravity reference recording}
  noise: {type: duration, default: 20 min, reference: 1 h, help: each self-noise recording}
  hot: {type: temperature, default: 35 degC, help: heat-soak temperature}
  customer: {type: str, default: "", help: "the customer the certificate names (empty: none stated)"}
  received: {type: str, default: "", help: "the date the item was received, YYYY-MM-DD (empty: not stated)"}
requires: [imu, table, temperature, multimeter]
steps:
  - include: {file: fog_tilt_table.yaml, with: {axis: "{axis}", steps: "{steps}"}}  # both positions
  - include: {file: earth_reference.yaml, with: {duration: "{earth}"}}
  - multimeter.read
  - record: {duration: "{noise}", label: noise/baseline}
  - analyze: {method: allan, segments: noise/baseline}
  - analyze: {method: psd, segments: noise/baseline}
  - analyze: {method: ord, segments: noise/baseline}
  - include: {file: heat_soak.yaml, with: {temperature: "{hot}", soak: 10 min}}
  - record: {duration: "{noise}", label: "noise/{hot:.0f}C"}
  - temperature.off
  - analyze: {method: temperature, segments: "noise/*", name: temperature-dependence}
  - analyze: {method: certificate}
