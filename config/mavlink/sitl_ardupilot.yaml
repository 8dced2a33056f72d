# A whole flight against ArduCopter software-in-the-loop, no mocap: the controller flies on the
# autopilot's own estimate (vehicle/odom). Start SITL (sim_vehicle.py -v ArduCopter, or the
# arducopter binary: it serves tcp:127.0.0.1:5760), then — docs/mavlink.md, "ArduPilot SITL":
#   ros2 run adaptive_smc mavlink_bridge --ros-args --params-file <this>
#   ros2 run adaptive_smc controller --ros-args --params-file <this> -r odom:=vehicle/odom
# With auto_engage the bridge switches to GUIDED_NOGPS and arms by itself, retrying while
# ArduPilot refuses (its EKF needs ~25 s after boot). The controller waits for that (engage),
# then holds the ground for 5 s (ArduCopter's ~4 s on the ground) and climbs to 1 m in 4 s.
mavlink_bridge:
  ros__parameters:
    connection:
      url: tcp:127.0.0.1:5760
      heartbeat_timeout_s: 3.0
    autopilot: ardupilot
    setpoint: {rate_hz: 100.0, mode: attitude, command_timeout_s: 0.3, stale_action: stop}
    thrust:
      hover_throttle: 0.39              # MOT_THST_HOVER of the SITL quad (check: param show)
      max_thrust_n: 20.1                # 0.8 kg × 9.81 / 0.39; adaptation absorbs the rest
      curve: linear
    ardupilot_set_guid_options: true    # SITL: let the bridge set GUID_OPTIONS bit 3
    mocap: {enabled: false}             # SITL has its own position (simulated GPS)
    telemetry: {attitude_rate_hz: 50.0, local_position_rate_hz: 50.0, sys_status_rate_hz: 2.0}
    auto_engage: true
    auto_timeout_s: 120.0
    auto_retry_s: 2.0
controller:
  ros__parameters:
    formulation: cascaded               # the attitude reference is what goes over MAVLink
    adaptive: true
    odom_timeout_s: 0.5                 # the estimate arrives at 50 Hz, not Vicon's 100
    engage:
      vehicle_state_topic: vehicle/state  # command only while armed in offboard; t = 0 then
    reference:
      kind: step                        # from home on the ground up to 1 m, facing north
      step: {start_m: [0.0, 0.0, 0.0], end_m: [0.0, 0.0, 1.0], time_s: 5.0, rise_s: 4.0,
             yaw_rad: 1.5708}           # ENU yaw: north, SITL's default heading
