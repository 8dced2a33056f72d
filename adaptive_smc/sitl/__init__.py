"""Software-in-the-loop with real autopilot firmware: everything around the ArduCopter and PX4
SITL binaries that is not the product's nodes. ``physics``: our plant as the firmware's
physics (the paper's wall through a real autopilot)."""
