# mavlink_bridge for an ArduCopter vehicle: attitude targets in GUIDED_NOGPS, mocap forwarded to
# EKF3 (VISO_TYPE = 1, EK3_SRC1_POSXY/POSZ/YAW = ExternalNav on the vehicle).
#   ros2 run adaptive_smc mavlink_bridge --ros-args --params-file <this>
# Every parameter, its unit and range: docs/parameters.md; the guide: docs/mavlink.md.
mavlink_bridge:
  ros__parameters:
    connection:
      url: /dev/ttyACM0                 # or udpin:0.0.0.0:14550, tcp:HOST:5760
      baud: 921600
      source_system: 1
      source_component: 191
      heartbeat_timeout_s: 3.0
    autopilot: ardupilot
    setpoint:
      rate_hz: 100.0                    # GUID_TIMEOUT (3 s) levels the vehicle if it stops
      mode: attitude
      command_timeout_s: 0.2
      stale_action: stop
    thrust:                             # MUST match the vehicle (docs/mavlink.md, "thrust")
      hover_throttle: 0.35              # MOT_THST_HOVER
      max_thrust_n: 22.4                # controller mass × g / hover_throttle (0.8 kg model)
      curve: linear                     # ArduPilot linearises with MOT_THST_EXPO
    # GUID_OPTIONS bit 3 (8) makes SET_ATTITUDE_TARGET thrust a thrust, not a climb rate.
    # false: the bridge refuses offboard until it is set on the vehicle; true: it sets it.
    ardupilot_set_guid_options: false
    ekf_origin:                         # no GPS indoors: EKF3 needs an origin for mocap
      enabled: true
      latitude_deg: 47.3977
      longitude_deg: 8.5456
      altitude_m: 488.0
    mocap:
      enabled: true
      message: vision_position_estimate
      rate_hz: 50.0
    telemetry:
      attitude_rate_hz: 50.0
      local_position_rate_hz: 30.0
      sys_status_rate_hz: 2.0
    auto_engage: false
