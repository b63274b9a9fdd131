# The statements every certificate makes, as the laboratory words them (the PDF's "Traceability and
# statements" and the JSON's `statements` and `traceability`). Edit the wording here; the names in
# braces are filled in by `rig certificate`.

# always made, in this order
statements:
  - The results relate only to the item calibrated.
  - This certificate shall not be reproduced except in full without the written approval of the laboratory.
  - No recommendation on the calibration interval is made (ISO/IEC 17025:2017 §7.8.4.3).

# first, when the runs were made on the simulated rig
simulated: "Made on the SIMULATED rig: the values describe the simulator, not a physical item."

# first of all, when a run was not complete ({mark}: PROVISIONAL — run <id> not complete)
provisional: >-
  {mark}: issued before the run ended (see the status under methods and procedures); its results may
  change, and it is not entered in the calibration history.

# {latitude_deg}: the site latitude in degrees; {gravity}: local gravity in m/s²; {gravity_source}: whence
traceability: >-
  The tilt-table input angle is traceable to the SI metre through the table gauge and the bridge length,
  the time base through the observatory GNSS clock, and the temperatures through the calibrated
  thermometer, each with the certificate listed under reference equipment. Earth-rotation results use
  the IERS nominal rate 7.292115e-5 rad/s and the site latitude {latitude_deg:g}°; gravity results use
  g = {gravity:.5f} m/s² ({gravity_source}).
