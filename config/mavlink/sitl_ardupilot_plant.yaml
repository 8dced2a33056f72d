# Overlay of `adaptive-smc sitl --autopilot ardupilot --physics plant` (after the case file):
# the plant node is the firmware's physics and stands in for the Vicon room, so the controller
# flies on its `odom` (consistent velocity: no bias observer), and the settle gate watches the
# autopilot's estimate, which converges on the simulated GPS after boot.
controller:
  ros__parameters:
    formulation: cascaded               # the attitude reference is what goes over MAVLink
    odom_timeout_s: 0.5
    odometry:
      velocity_bias_time_constant_s: 0.0
    engage:
      settle_topic: vehicle/odom
