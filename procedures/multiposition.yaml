# All six axes with their biases (beyond the reference method): quiet recordings on the pier with the
# sensor set down on each of its faces in turn, so that every accelerometer sees +g, -g and 0 and every
# gyro two or more different earth rates (the paper, end of section 3.1.2). From the same recordings:
# each accelerometer's scale factor, bias and misalignment (gravity-multiposition) and each gyro's
# scale factor and bias (earth-multiposition). A face names the axis that points up; drop from `faces`
# those the mounting does not allow (the fits need four faces that excite each axis both ways, or say
# which terms they cannot separate). The segment labels carry the orientation (h<heading>/<face>).
procedure: multiposition
title: Multi-position recording on the pier (biases, scale factors and misalignment of all six axes)
revision: 1
parameters:
  duration: {type: duration, default: 30 min, help: quiet recording on each face}
  stream: {type: str, default: mp, help: "segment name: earth-mp/<stream>/..."}
  heading: {type: float, default: 0, help: "heading of X, degrees from north, before the sensor is tipped onto a face"}
  faces: {type: "list[str]", default: [Zup, Zdown, Yup, Ydown, Xup, Xdown], help: "faces to record, named by the axis that points up (Zup: level)"}
requires: [imu]
steps:
  - for_each:
      var: face
      values: "{faces}"
      steps:
        - prompt:
            message: "Set sensor {sensor} down on the pier with {face} (the axis named points up or down), X towards {heading:.0f} degrees from north before tipping it; leave the room"
            choices: [ready, abort]
            mount: {setup: pier, axis: HJY, position: 1, heading_deg: "{heading}", face: "{face}"}
        - imu.check
        - record: {duration: "{duration}", label: "earth-mp/{stream}/h{heading:.0f}/{face}"}
  - analyze: {method: gravity-multiposition, segments: "earth-mp/{stream}/*", name: "gravity-multiposition-{stream}"}
  - analyze: {method: earth-multiposition, segments: "earth-mp/{stream}/*", name: "earth-multiposition-{stream}"}
