# mavlink_bridge for a PX4 vehicle (or PX4 SITL): attitude targets in OFFBOARD, Vicon/mocap
# forwarded as ODOMETRY to EKF2 (set EKF2_EV_CTRL, EKF2_HGT_REF = vision on the vehicle).
#   ros2 run adaptive_smc mavlink_bridge --ros-args --params-file <this>
# Every parameter, its unit and range: docs/parameters.md; the guide: docs/mavlink.md.
mavlink_bridge:
  ros__parameters:
    connection:
      url: udpin:0.0.0.0:14540          # PX4's onboard/offboard MAVLink instance sends here
      source_system: 1                  # the companion computer shares the vehicle's id
      source_component: 191             # MAV_COMP_ID_ONBOARD_COMPUTER
      target_system: 0                  # 0: the first autopilot heard
      heartbeat_timeout_s: 3.0
    autopilot: px4
    setpoint:
      rate_hz: 100.0                    # PX4 needs > 2 Hz; COM_OF_LOSS_T (1 s) is its failsafe
      mode: attitude
      command_timeout_s: 0.2
      stale_action: stop                # let PX4's offboard-loss failsafe act
    thrust:                             # MUST match the vehicle (docs/mavlink.md, "thrust")
      hover_throttle: 0.5               # MPC_THR_HOVER
      max_thrust_n: 15.7                # controller mass × g / hover_throttle (0.8 kg model)
      curve: linear                     # PX4 linearises with THR_MDL_FAC
    mocap:
      enabled: true
      message: odometry                 # EKF2 ignores ATT_POS_MOCAP
      frame: local_frd
      rate_hz: 50.0
    telemetry:
      attitude_rate_hz: 50.0
      local_position_rate_hz: 30.0
      sys_status_rate_hz: 2.0
    auto_engage: false                  # arm / start offboard with the services
