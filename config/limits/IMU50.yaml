# Acceptance limits for the iXblue IMU50 (the lab's own specification; edit per model or customer).
# Scale factors are checked against nominal ± tolerance; the noise terms against an upper limit.
# Guarded acceptance (ILAC-G8:09/2019 §4.2.2): the acceptance zone is the tolerance zone shrunk by the
# guard band w on each side; w = guard_band_k × U for every result with an expanded uncertainty U: the
# scale factors and the noise terms fitted with their U (IEEE 952 fit). A noise term the recording can
# only bound passes when its 95 % upper bound is below the limit and is marginal otherwise;
# noise_guard_band × limit is the guard band of a noise value read off without U (results analysed
# before the fit).
model: IMU50
guard_band_k: 1.0
noise_guard_band: 10 %
decision_rule: >-
  Guarded acceptance (ILAC-G8:09/2019): PASS when the measured value lies inside the tolerance reduced
  by the guard band w on each side (w = U, k = 2, for scale factors and for noise terms fitted with
  their uncertainty); FAIL when it lies outside the tolerance widened by w; MARGINAL otherwise, where
  conformity can be neither confirmed nor excluded at about 95 % coverage. A noise term the recording
  only bounds passes when its 95 % upper bound is below the limit, and is MARGINAL otherwise.
scale_factors:
  - channels: [HJX, HJY, HJZ]
    nominal: 201000          # counts/(rad/s)
    tolerance: 2 %
  - channels: [HNX, HNY, HNZ]
    nominal: 412000          # counts/(m/s^2)
    tolerance: 5 %
noise:
  - channels: [HJX, HJY, HJZ]
    quantity: arw
    max: 0.005               # deg/sqrt(h)
  - channels: [HJX, HJY, HJZ]
    quantity: bias_instability
    max: 0.05                # deg/h
  - channels: [HNX, HNY, HNZ]
    quantity: arw            # velocity random walk
    max: 0.005               # m/s/sqrt(h)
