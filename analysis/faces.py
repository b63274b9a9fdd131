"""The six faces a sensor can be set down on, as the orientation each gives (kept free of heavy
imports: the procedure schema reads it when it validates a prompt's mount)."""

#: face (the sensor axis that points up) → (roll about X, then pitch about Y), degrees; see
#: :mod:`analysis.orientations` for the frame
FACES: dict[str, tuple[float, float]] = {
    "Zup": (0.0, 0.0), "Zdown": (180.0, 0.0),
    "Yup": (90.0, 0.0), "Ydown": (-90.0, 0.0),
    "Xup": (0.0, -90.0), "Xdown": (0.0, 90.0),
}
