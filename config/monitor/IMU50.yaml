# What `rig monitor` flags on a deployed IMU50, beside the certificate's own U and the certificate's
# limits file (config/limits/IMU50.yaml: the scale-factor tolerances and the noise maxima).
model: IMU50
availability_min: 99 %          # of the day covered by data
max_gaps: 0
max_overlaps: 0
timing_quality_min: 80          # %, the lowest blockette 1001 value of the day's records
# the largest difference between the means of two consecutive hours: a bias step shows as one
hourly_step_max_gyro: 0.05 deg/h
hourly_step_max_accelerometer: 0.3 mg
# the day's PPSD median over the band against the certificate's self-noise (white, 2 N^2)
psd_band: [0.1 Hz, 0.5 Hz]
psd_window: 1 h
psd_excess_max_db: 6.0
# the quietest hours of the day (least vibration on the vertical accelerometer) give the earth rate and gravity
quiet_hours: 6
