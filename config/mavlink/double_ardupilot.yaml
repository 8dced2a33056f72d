# Overlay for `adaptive-smc fly --case <case>.yaml --via-mavlink ardupilot`: layered over the
# case file for the plant and the bridge (fly sets the UDP port of both ends). The plant becomes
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
      ground_wait_s: 2.0                # shortened from its ~4 s
      guided_options: 0
      thrust_max_n: 18.0
      thrust_model_factor: 0.0
mavlink_bridge:
  ros__parameters:
    autopilot: auto
    setpoint: {rate_hz: 100.0, mode: attitude, command_timeout_s: 0.2, stale_action: stop,
               idle_throttle: 0.436}  # the plant sends no odometry before the vehicle
                                      # lifts, so the controller cannot lift it: the idle
                                      # stream (hover) does, after the ground wait
    thrust: {hover_throttle: 0.436, max_thrust_n: 18.0, curve: linear}
    ardupilot_set_guid_options: true
    ekf_origin: {enabled: true}
    mocap: {enabled: true, message: vision_position_estimate, rate_hz: 50.0}
    auto_engage: true
    controller_state_topic: ""          # the plant publishes no odometry before the double is
                                        # engaged (docs/vehicle-double.md): don't wait for it
    auto_timeout_s: 60.0
    auto_retry_s: 0.5
