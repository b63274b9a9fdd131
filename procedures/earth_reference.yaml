# Earth rotation and gravity as calibration references (paper, sections 2.1, 2.2 and 3.1, Tables 3 and 5):
# the level sensor records undisturbed in the quiet basement; the offsets of the FOGs against
# Omega*sin(lat) and Omega*cos(lat), and of the vertical accelerometer against local g, per 60 s section.
# The paper recorded sensor 0083 from 27 November to 2 December 2019 with a two-hour break, two quiet
# streams of about 2.5 days each: the defaults (2 x 59 h, about 5 days); each stream is analysed on its
# own and the certificate pools the streams.
procedure: earth_reference
title: Earth-rotation and gravity reference recording
revision: 2
parameters:
  duration: {type: duration, default: 59 h, help: length of each quiet stream}
  streams: {type: "list[str]", default: [stream1, stream2], help: "names of the quiet streams: segments earth/<stream>"}
  heading: {type: float, default: 30.0, help: "azimuth of the sensor's X axis, degrees from north"}
requires: [imu]
steps:
  - prompt:
      message: "Place sensor {sensor} level on the pedestal, X axis at {heading} degrees from north; leave the room"
      choices: [ready, abort]
      mount: {setup: pier, axis: HJY, position: 1, heading_deg: "{heading}"}
  - imu.check
  - for_each:
      var: stream
      values: "{streams}"
      type: str
      steps:
        - record: {duration: "{duration}", label: "earth/{stream}"}
        - analyze: {method: earth-rotation, segments: "earth/{stream}", name: "earth-rotation-{stream}"}
        - analyze: {method: gravity, channel: HNZ, segments: "earth/{stream}", name: "gravity-HNZ-{stream}"}
        # the longest quiet record of a campaign: the certificate's bias instability comes from it
        - analyze: {method: allan, segments: "earth/{stream}", name: "allan-earth-{stream}"}
