# A whole flight against PX4 software-in-the-loop with the SIH simulator (airframe 10040, no
# Gazebo), no mocap: the controller flies on PX4's own estimate (vehicle/odom). One command does
# it all (docs/mavlink.md, "Real SITL"):
#   adaptive-smc sitl --autopilot px4 --binary <build>/bin/px4 --out flights/px4
# or by hand, with PX4 SITL running (its offboard link sends to udp 127.0.0.1:14540):
#   ros2 run adaptive_smc mavlink_bridge --ros-args --params-file <this>
#   ros2 run adaptive_smc controller --ros-args --params-file <this> -r odom:=vehicle/odom
# The bridge streams its idle setpoint, waits for the controller's fresh odometry, requests
# OFFBOARD, confirms it over 3 HEARTBEATs, arms, confirms, hands over. The controller then
# takes off from where the vehicle stands, holds 1 m for 60 s, flies the paper's dip
# 0.25-1.25 m above take-off (15 s period, 80 s), lands and asks the bridge to disarm.
mavlink_bridge:
  ros__parameters:
    connection:
      url: udpin:127.0.0.1:14540        # loopback only
      heartbeat_timeout_s: 2.5          # PX4 beats at 1 Hz
    autopilot: px4
    setpoint: {rate_hz: 100.0, mode: attitude, command_timeout_s: 0.3, stale_action: stop}
    thrust:
      hover_throttle: 0.0               # 0 = read MPC_THR_HOVER from the vehicle at connect
      max_thrust_n: 0.0                 # 0 = through the hover point: hover_thrust_n / hover
      hover_thrust_n: 7.848             # the controller's model weight (0.8 kg x 9.81)
      curve: linear                     # PX4 linearises with THR_MDL_FAC
    mocap: {enabled: false}
    telemetry: {attitude_rate_hz: 50.0, local_position_rate_hz: 50.0, sys_status_rate_hz: 2.0,
                extended_sys_state_rate_hz: 5.0}
    auto_engage: true
    auto_timeout_s: 180.0               # EKF2 aligns ~70 s after boot with SIH's IMU noise
    auto_retry_s: 1.0
controller:
  ros__parameters:
    formulation: cascaded               # the attitude reference is what goes over MAVLink
    adaptive: true
    odom_timeout_s: 0.5                 # the estimate arrives at 50 Hz, not Vicon's 100
    odometry:
      # the autopilot's estimate reports a velocity whose mean is not its position's
      # derivative (SITL holds: PX4 v1.15.4 3 / 4 / -6 mm/s; ArduCopter 4.7-dev ~16 mm/s);
      # the sliding surface then holds a steady position error (ArduCopter: 11 mm per axis).
      # Its slow part is taken from the position (adaptive_smc/core/velocity_bias.py)
      velocity_bias_time_constant_s: 2.0
    engage:
      vehicle_state_topic: vehicle/state
      settle_s: 3.0                     # ready only once the estimate stays within 0.4 m for 3 s:
      settle_m: 0.4                     # after boot it converges by metres; then SIH v1.15's GPS
                                        # (0.2 m / 0.5 m white noise per fix, sensor_gps_sim)
                                        # keeps the standing estimate moving 4-32 cm per 3 s, and
                                        # a 5 cm gate never opened (docs/mavlink.md)
    mission:
      enabled: true                     # take off from where it stands, relative reference
      spool_s: 1.0                     # PX4 COM_SPOOLUP_TIME
      climb_s: 4.0
      duration_s: 144.0                 # hold_dip: 60 + 4 + 80 s, then land
      land_speed_mps: 0.3
      airborne_height_m: 0.1            # adaptation frozen below this (and while on_ground)
      disarm_service: mavlink_bridge/disarm
      land_service: mavlink_bridge/land  # if the disarm stays refused (the autopilot lands)
    reference:
      kind: hold_dip                    # relative to the take-off point and heading
      # On GPS the dip stays 1-2 m above the take-off point, not the paper's 0.25 m: PX4 SIH's
      # GPS-based height is 0.27 m below to 0.94 m above the truth in the hold and drifted
      # 0.67 m within one 60-s hold (v1.15.4; the ulogs' groundtruth), so a 0.25-m dip met the
      # real ground and PX4 disarmed on landing (1 of 3 runs). The mocap overlay restores the
      # paper's dip (docs/mavlink.md, "Every release").
      hold_dip: {hold_z_m: 1.0, hold_s: 60.0, transition_s: 4.0, z_low_m: 1.0,
                 z_high_m: 2.0, period_s: 15.0, dip_s: 80.0, yaw_rad: 0.0}
