# Overlay for `adaptive-smc fly --case <case>.yaml --via-mavlink ardupilot`: layered over the
# case file for the plant and the bridge (fly sets the UDP port of both ends). The plant becomes
# a simulated ArduCopter (docs/vehicle-double.md) with its default GUID_OPTIONS = 0 (thrust read
# as a climb rate); the bridge sets bit 3, sends the EKF origin, switches to GUIDED_NOGPS and
# arms, retrying while the simulated EKF is not ready.
plant:
  ros__parameters:
    command:
      source: mavlink
    mavlink:
      autopilot: ardupilot
      ekf_ready_delay_s: 3.0            # shortened from ArduCopter's ~25 s
      ground_wait_s: 2.0                # shortened from its ~4 s
      guided_options: 0
      thrust_max_n: 18.0
      thrust_model_factor: 0.0
mavlink_bridge:
  ros__parameters:
    autopilot: auto
    setpoint: {rate_hz: 100.0, mode: attitude, command_timeout_s: 0.2, stale_action: stop}
    thrust: {hover_throttle: 0.436, max_thrust_n: 18.0, curve: linear}
    ardupilot_set_guid_options: true
    ekf_origin: {enabled: true}
    mocap: {enabled: true, message: vision_position_estimate, rate_hz: 50.0}
    auto_engage: true
    auto_timeout_s: 60.0
    auto_retry_s: 0.5
