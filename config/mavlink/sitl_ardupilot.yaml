# A whole flight against ArduCopter software-in-the-loop (the arducopter binary, built-in quad
# model), no mocap: the controller flies on ArduPilot's own estimate (vehicle/odom). One command
# does it all (docs/mavlink.md, "Real SITL"):
#   adaptive-smc sitl --autopilot ardupilot --binary <ardupilot>/build/sitl/bin/arducopter --out DIR
# or by hand, with SITL running (it serves tcp:127.0.0.1:5760 and boots when the first client
# connects):
#   ros2 run adaptive_smc mavlink_bridge --ros-args --params-file <this>
#   ros2 run adaptive_smc controller --ros-args --params-file <this> -r odom:=vehicle/odom
# ArduCopter's EKF has a position ~40 s after boot (LOCAL_POSITION_NED only then); the bridge
# waits for the controller's fresh odometry, sets GUID_OPTIONS bit 3, requests GUIDED_NOGPS and
# confirms it over 3 HEARTBEATs (ArduCopter falls back to STABILIZE ~0.2 s after "ArduPilot
# Ready": its RC channel 5 selects FLTMODE6), arms, confirms, hands over. The controller takes
# off from where the vehicle stands, holds 1 m for 60 s, flies the paper's dip 0.25-1.25 m above
# take-off (15 s period, 80 s), lands and asks the bridge to disarm.
mavlink_bridge:
  ros__parameters:
    connection:
      url: tcp:127.0.0.1:5760           # loopback only
      heartbeat_timeout_s: 2.5          # ArduCopter beats at 1 Hz
    autopilot: ardupilot
    setpoint: {rate_hz: 100.0, mode: attitude, command_timeout_s: 0.3, stale_action: stop,
               takeoff_height_m: 1.0}  # --controller autopilot: GUIDED's NAV_TAKEOFF height
    thrust:
      hover_throttle: 0.0               # 0 = read MOT_THST_HOVER from the vehicle at connect
      max_thrust_n: 0.0                 # 0 = through the hover point: hover_thrust_n / hover
      hover_thrust_n: 7.848             # the controller's model weight (0.8 kg x 9.81)
      curve: linear                     # ArduCopter linearises with MOT_THST_EXPO
    ardupilot_set_guid_options: true    # SITL: let the bridge set GUID_OPTIONS bit 3
    mocap: {enabled: false}             # SITL has its own position (simulated GPS)
    telemetry: {attitude_rate_hz: 50.0, local_position_rate_hz: 50.0, sys_status_rate_hz: 2.0,
                extended_sys_state_rate_hz: 5.0}
    auto_engage: true
    auto_timeout_s: 150.0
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
      settle_s: 3.0                     # ready only once the estimate stays within 5 cm for 3 s
      settle_m: 0.05                    # (it converges for seconds after boot)
    mission:
      enabled: true                     # take off from where it stands, relative reference
      spool_s: 3.0                     # ArduCopter: motors held 2 s after arming, 0.5 s spool-up
      climb_s: 4.0
      duration_s: 144.0                 # hold_dip: 60 + 4 + 80 s, then land
      land_speed_mps: 0.3
      airborne_height_m: 0.1            # adaptation frozen below this (and while on_ground)
      disarm_service: mavlink_bridge/disarm
      land_service: mavlink_bridge/land  # if the disarm stays refused (the autopilot lands)
    reference:
      kind: hold_dip                    # relative to the take-off point and heading
      hold_dip: {hold_z_m: 1.0, hold_s: 60.0, transition_s: 4.0, z_low_m: 0.25,
                 z_high_m: 1.25, period_s: 15.0, dip_s: 80.0, yaw_rad: 0.0}
