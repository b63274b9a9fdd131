# Temperature effects (paper, sections 2.4 and 3.3): sensor under the insulating cover with the heat
# lamps, the tilt bridge placed directly on the step table (input angle asin(h/L) = 2.46914e-3 rad +- 3.29e-6 rad,
# geometry.temperature_setup of the rig file), the multimeter probe beside the controller's and logged
# throughout (every recording.reading_interval). First a baseline at the basement temperature (~14-15 C,
# controller off), then at each setpoint up to 50 C: heat and soak for one hour, record 55 min of
# self-noise, take 16 HJY tilt steps. Finally the median sqrt(PSD) per half-octave against the
# multimeter temperature with linear fits at 0.125, 1, 8 and 45.255 Hz, and one HJY scale factor per
# temperature (Table 7, Figure 9; these are not pooled into the certificate's basement calibration).
procedure: temperature_sweep
title: Self-noise and HJY tilt scale factor against temperature
revision: 2
parameters:
  temperatures: {type: "list[temperature]", default: [20 degC, 25 degC, 30 degC, 35 degC, 40 degC, 45 degC, 50 degC], help: chamber setpoints above the baseline}
  soak: {type: duration, default: 1 h, help: heating time at each setpoint before the recordings}
  noise: {type: duration, default: 55 min, help: length of each self-noise recording}
  steps: {type: int, default: 16, min: 2, help: HJY tilt steps at each temperature}
  dwell: {type: duration, default: 20 s, help: quiet time recorded after each tilt step}
  tolerance: {type: temperature_difference, default: 0.5 K, help: stability band of the chamber}
requires: [imu, table, temperature, multimeter]
steps:
  - prompt:
      message: "Temperature set-up: tilt bridge directly on the step table, sensor {sensor} on it with HJY along the tilt axis, both temperature probes near its top, cover on"
      choices: [ready, abort]
      mount: {setup: tilt_direct, axis: HJY, position: 1}
  - temperature.off
  - multimeter.read
  - table.home
  - record: {duration: "{noise}", label: noise/baseline}
  - segment:
      label: temperature/HJY/baseline
      steps:
        - record: {duration: "{dwell}"}
        - repeat:
            count: "{steps}"
            as: n
            steps:
              - segment:
                  label: "temperature/HJY/baseline/step{n:02d}"
                  steps:
                    - table.step: {direction: alternate}
                    - record: {duration: "{dwell}"}
  - analyze: {method: tilt, channel: HJY, segments: temperature/HJY/baseline, setup: direct, name: tilt-HJY-baseline}
  - for_each:
      var: T
      values: "{temperatures}"
      type: temperature
      steps:
        - include: {file: heat_soak.yaml, with: {temperature: "{T}", soak: "{soak}", tolerance: "{tolerance}"}}
        - record: {duration: "{noise}", label: "noise/{T:.0f}C"}
        - segment:
            label: "temperature/HJY/{T:.0f}C"
            steps:
              - record: {duration: "{dwell}"}
              - repeat:
                  count: "{steps}"
                  as: n
                  steps:
                    - segment:
                        label: "temperature/HJY/{T:.0f}C/step{n:02d}"
                        steps:
                          - table.step: {direction: alternate}
                          - record: {duration: "{dwell}"}
        - analyze: {method: tilt, channel: HJY, segments: "temperature/HJY/{T:.0f}C", setup: direct, name: "tilt-HJY-{T:.0f}C"}
  - temperature.off
  - analyze: {method: temperature, segments: "noise/*", name: temperature-dependence}
