# A whole flight against PX4 software-in-the-loop (make px4_sitl gz_x500), no mocap: the
# controller flies on PX4's own estimate (vehicle/odom). PX4 SITL's offboard link sends to
# udp 14540. Without an RC, allow offboard without it: param set COM_RCL_EXCEPT 4.
#   ros2 run adaptive_smc mavlink_bridge --ros-args --params-file <this>
#   ros2 run adaptive_smc controller --ros-args --params-file <this> -r odom:=vehicle/odom
# With auto_engage the bridge streams for 1 s, switches to OFFBOARD and arms; the controller
# waits for that (engage), then climbs from the ground to 1 m between 2 s and 6 s.
mavlink_bridge:
  ros__parameters:
    connection:
      url: udpin:0.0.0.0:14540
    autopilot: px4
    setpoint: {rate_hz: 100.0, mode: attitude, command_timeout_s: 0.3, stale_action: stop}
    thrust:
      hover_throttle: 0.6               # MPC_THR_HOVER of the gz x500 (check: param show)
      max_thrust_n: 13.1                # 0.8 kg × 9.81 / 0.6; adaptation absorbs the rest
      curve: linear
    mocap: {enabled: false}
    telemetry: {attitude_rate_hz: 50.0, local_position_rate_hz: 50.0, sys_status_rate_hz: 2.0}
    auto_engage: true
    auto_timeout_s: 120.0
controller:
  ros__parameters:
    formulation: cascaded               # the attitude reference is what goes over MAVLink
    adaptive: true
    odom_timeout_s: 0.5                 # the estimate arrives at 50 Hz, not Vicon's 100
    engage:
      vehicle_state_topic: vehicle/state  # command only while armed in offboard; t = 0 then
    reference:
      kind: step                        # from home on the ground up to 1 m
      step: {start_m: [0.0, 0.0, 0.0], end_m: [0.0, 0.0, 1.0], time_s: 2.0, rise_s: 4.0,
             yaw_rad: 0.0}              # ENU yaw: east, the gz world's x; set your heading
