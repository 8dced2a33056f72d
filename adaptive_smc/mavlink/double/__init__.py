"""The vehicle double: a simulated PX4 or ArduCopter speaking MAVLink (docs/vehicle-double.md).

It is our model of the real autopilots; where real SITL disagrees, the double is corrected
(each learned behaviour has a test). Modules: :mod:`.vehicle_double` (the autopilot's rules
and message handling), :mod:`.setpoint` (how each autopilot reads SET_ATTITUDE_TARGET),
:mod:`.flight` (onboard attitude/rate control), :mod:`.telemetry` (streams and contents),
:mod:`.onboard_params` (the PARAM table), :mod:`.params` (configuration), :mod:`.runner`
(threads / lock-step stepping around the plant).
"""
