# Overlay for `adaptive-smc fly --case <case>.yaml --via-mavlink px4`: layered over the case file
# for the plant and the bridge (fly sets the UDP port of both ends). The plant becomes a
# simulated PX4 (docs/vehicle-double.md); the bridge streams, requests OFFBOARD and arms.
plant:
  ros__parameters:
    command:
      source: mavlink
    mavlink:
      autopilot: px4
      wait_for_client: false            # PX4 boots and streams at once
      ekf_ready_delay_s: 2.0            # shortened (a real PX4 takes a few seconds)
      ground_wait_s: 1.0                # PX4 COM_SPOOLUP_TIME
      thrust_max_n: 18.0                # the simulated propulsion: linear, 4 × 4.5 N
      thrust_model_factor: 0.0
mavlink_bridge:
  ros__parameters:
    autopilot: auto                     # detected from the double's HEARTBEAT (px4)
    setpoint: {rate_hz: 100.0, mode: attitude, command_timeout_s: 0.2, stale_action: stop,
               idle_throttle: 0.436}  # the plant sends no odometry before the vehicle
                                      # lifts, so the controller cannot lift it: the idle
                                      # stream (hover) does, after the ground wait
    thrust: {hover_throttle: 0.436, max_thrust_n: 18.0, curve: linear}   # = the double's
    mocap: {enabled: true, message: odometry, frame: local_frd, rate_hz: 50.0}
    auto_engage: true
    controller_state_topic: ""          # the plant publishes no odometry before the double is
                                        # engaged (docs/vehicle-double.md): don't wait for it
    auto_timeout_s: 60.0
    auto_retry_s: 0.5
