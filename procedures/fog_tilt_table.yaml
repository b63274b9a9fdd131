# FOG tilt-table scale factor of one gyro axis in both sensor positions (paper, section 2.1).
# The table tilts the bridge by theta = arcsin(a*h/L) = 8.23e-4 rad per 1 mm step (a = 1/3, L = 405 mm);
# the paper takes 16 steps in each of two positions per axis (32 steps), the sensor turned by 180 degrees
# between them to mitigate its misalignment on the bridge (section 3.1.1): the tilt leaking into the
# other axes changes sign with the turn, but the sensing axis' cosine error does not (it is in the
# budget). Each position is analysed on its own; the certificate pools both into one set of 2 x 16 steps.
procedure: fog_tilt_table
title: FOG tilt-table scale factor, one axis, both positions
revision: 2
parameters:
  axis: {type: channel, default: HJY, choices: [HJX, HJY, HJZ], help: gyro axis under test}
  positions: {type: "list[int]", default: [1, 2], help: "sensor positions (2: turned by 180 degrees)"}
  steps: {type: int, default: 16, min: 2, help: number of table steps per position}
  dwell: {type: duration, default: 20 s, help: quiet time recorded after each step}
requires: [imu, table]
steps:
  - for_each:
      var: position
      values: "{positions}"
      type: int
      steps:
        - prompt:
            message: "Tilt bridge, {axis} along the tilt axis: put sensor {sensor} in position {position} (1: as marked; 2: turned by 180 degrees about the vertical)"
            choices: [ready, abort]
            mount: {setup: tilt_lever, axis: "{axis}", position: "{position}"}
        - table.home
        - wait: 30 s
        - segment:
            label: "tilt/{axis}/pos{position}"
            steps:
              - record: {duration: "{dwell}"}
              - repeat:
                  count: "{steps}"
                  as: n
                  steps:
                    - segment:
                        label: "tilt/{axis}/pos{position}/step{n:02d}"
                        steps:
                          - table.step: {direction: alternate}
                          - record: {duration: "{dwell}"}
        - analyze: {method: tilt, channel: "{axis}", segments: "tilt/{axis}/pos{position}"}
