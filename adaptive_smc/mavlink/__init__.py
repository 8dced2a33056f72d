"""MAVLink layer: the only place where NED/FRD appears. No ROS imports anywhere in it.

Pure (Python + NumPy):

* :mod:`.frames` — ENU/FLU (ROS, REP-103) ↔ NED/FRD (MAVLink) conversions of world vectors,
  body vectors, attitude quaternions, yaw and covariances.
* :mod:`.thrust_model` — collective thrust [N] ↔ normalised throttle [0, 1].
* :mod:`.autopilot` — PX4 / ArduCopter identities and mode numbers.
* :mod:`.setpoint` — SET_ATTITUDE_TARGET contents; pairing of cmd/attitude with cmd/wrench.
* :mod:`.mocap`, :mod:`.telemetry` — mocap out, vehicle state in.
* :mod:`.bridge_config`, :mod:`.double_params` — configurations.

With pymavlink:

* :mod:`.link` — one MAVLink 2 link (URLs, filtered receive, counters, signing).
* :mod:`.commands`, :mod:`.vehicle_commands` — request/answer transactions; arming, offboard.
* :mod:`.bridge` — the bridge core (the ``mavlink_bridge`` node wraps it).
* :mod:`.vehicle_double` and ``double_*`` — the simulated PX4 / ArduCopter (docs/vehicle-double.md).
"""
