# The calibration laboratory as its certificates name it (ISO/IEC 17025:2017 7.8.2.1 b).
# `rig certificate --lab FILE` reads another; the rig file names the rig and its site.
name: Sixcal calibration laboratory
address: "Ludwig-Maximilians-Universität München, Geophysical Observatory, Ludwigshöhe 8, 82256 Fürstenfeldbruck, Germany"
accreditation: null        # e.g. "DAkkS D-K-12345-01-00 (ISO/IEC 17025)"; null: not accredited
contact: null
