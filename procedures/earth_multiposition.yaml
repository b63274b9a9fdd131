# Earth rate without the bias (beyond the reference method): the quiet earth-rotation
# recording of earth_reference.yaml, repeated in several orientations on the pier. Level at four
# headings (X to north, east, south, west: each horizontal gyro sees +/-Omega*cos(lat) and zero), then
# on its side (rolled -90 degrees about X, Y down) where the mount allows: at heading 270 (X west, Z
# then south) Z sees -Omega*cos(lat) instead of +Omega*sin(lat), Y the vertical rate (right-handed
# frame, Z up: at heading 90 Z would point north and see +Omega*cos(lat), nearly its level rate).
# Each gyro then sees two or more different earth rates, and the analysis fits each one's scale factor (slope) and bias (intercept).
# The segment labels carry the orientation (h<heading>/r<roll>), so the analysis needs nothing else.
procedure: earth_multiposition
title: Earth-rotation recording in several orientations (gyro bias and scale factor)
revision: 1
parameters:
  duration: {type: duration, default: 30 min, help: quiet recording per orientation}
  stream: {type: str, default: mp1, help: "segment name: earth-mp/<stream>/..."}
  headings: {type: "list[float]", default: [0, 90, 180, 270], help: "level positions: headings of X, degrees from north"}
  side_headings: {type: "list[float]", default: [270], help: "positions on the side (rolled -90 deg about X); [] if the mount does not allow it"}
requires: [imu]
steps:
  - for_each:
      var: heading
      values: "{headings}"
      steps:
        - prompt:
            message: "Place sensor {sensor} level on the pier, X axis at {heading:.0f} degrees from north; leave the room"
            choices: [ready, abort]
            mount: {setup: pier, axis: HJY, position: 1, heading_deg: "{heading}"}
        - imu.check
        - record: {duration: "{duration}", label: "earth-mp/{stream}/h{heading:.0f}/r0"}
  - for_each:
      var: heading
      values: "{side_headings}"
      steps:
        - prompt:
            message: "Lay sensor {sensor} on its side on the pier (Y axis down: rolled -90 degrees about X), X axis at {heading:.0f} degrees from north; leave the room"
            choices: [ready, abort]
            mount: {setup: pier, axis: HJY, position: 1, heading_deg: "{heading}", roll_deg: -90}
        - imu.check
        - record: {duration: "{duration}", label: "earth-mp/{stream}/h{heading:.0f}/r-90"}
  - analyze: {method: earth-multiposition, segments: "earth-mp/{stream}/*", name: "earth-multiposition-{stream}"}
