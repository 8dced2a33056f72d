# Layered over sitl_px4.yaml by `adaptive-smc sitl --autopilot px4 --mocap truth`: PX4 SIH with
# GPS off and EKF2 on external vision only (sitl_px4_mocap.params), the simulated Vicon
# (adaptive_smc/live/vicon_node.py: SIH's ground truth, 100 Hz, 0.3 mm, 5 ms) on `odom`. The
# bridge forwards `odom` as ODOMETRY; the controller flies on the same `odom` (the paper's set-up:
# not remapped to vehicle/odom, which stays PX4's estimate and is recorded against the truth).
mavlink_bridge:
  ros__parameters:
    mocap: {enabled: true, message: odometry, frame: local_frd, rate_hz: 100.0}
controller:
  ros__parameters:
    odom_timeout_s: 0.5                 # Vicon at 100 Hz; a longer gap is the node's failsafe
