# Overlay for `adaptive-smc fly --case <case>.yaml --via-mavlink ardupilot`: layered over the
# case file for the plant, the controller and the bridge (fly sets the UDP port of both ends). The plant becomes
# a simulated ArduCopter (docs/vehicle-double.md) with its default GUID_OPTIONS = 0 (thrust read
# as a climb rate). Like ArduCopter SITL it stays silent until the bridge's first message, and
# 1 s after its boot it falls back to STABILIZE once; the bridge sets bit 3, sends the EKF
# origin, switches to GUIDED_NOGPS (again after that fall-back), and arms once the simulated
# EKF is ready.
plant:
  ros__parameters:
    command:
      source: mavlink
    mavlink:
      autopilot: ardupilot
      wait_for_client: true             # boot clock starts at the bridge's first message
      boot_ready_s: 0.5                 # "ArduPilot Ready", shortened from a few s
      mode_reset_s: 0.5                 # back in STABILIZE 0.5 s after ready (SITL: ~1 s)
      ekf_ready_delay_s: 3.0            # shortened from ArduCopter's ~25 s
      ground_wait_s: 0.0                # no wait on the ground (ArduCopter ~4 s): the vehicle lifts
                                        # on the controller's first command, whose time base starts
                                        # at the hand-over, as the direct run starts at t = 0
                                        # (`adaptive-smc sitl` flies the spool-up: mission.spool_s)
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
controller:
  ros__parameters:
    engage:
      vehicle_state_topic: vehicle/state  # command only while the bridge has the vehicle: the
                                          # flight's time base starts at the hand-over
