"""The plant as a firmware's physics: the protocol codecs (ArduPilot's JSON backend), the
autopilots' motor outputs mapped onto the plant's rotors, and the sensor models the firmware
reads. The firmware-facing side is NED/FRD (as in :mod:`adaptive_smc.mavlink`); the plant
stays ENU/FLU."""
