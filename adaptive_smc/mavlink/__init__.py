"""MAVLink layer: the only place where NED/FRD appears. No ROS imports anywhere in it.

Two packages over a shared protocol layer:

* :mod:`.bridge` — the bridge core that the ``mavlink_bridge`` node wraps: setpoints, mocap,
  telemetry, arming/offboard commands, the engagement sequence.
* :mod:`.double` — the simulated PX4 / ArduCopter (the plant's MAVLink mode, the "vehicle
  double"; docs/vehicle-double.md): our model of the real autopilots, which SITL corrects.

Shared by both (pure Python + NumPy, except :mod:`.link`, which uses pymavlink):

* :mod:`.frames` — ENU/FLU (ROS, REP-103) ↔ NED/FRD (MAVLink) conversions of world vectors,
  body vectors, attitude quaternions, yaw and covariances.
* :mod:`.thrust_model` — collective thrust [N] ↔ normalised throttle [0, 1].
* :mod:`.autopilot` — PX4 / ArduCopter identities and mode numbers.
* :mod:`.link` — one MAVLink 2 link (URLs, filtered receive, counters, signing).
"""
