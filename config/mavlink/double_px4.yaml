# Overlay for `adaptive-smc fly --case <case>.yaml --via-mavlink px4`: layered over the case file
# for the plant, the controller and the bridge (fly sets the UDP port of both ends). The plant
# becomes a simulated PX4 (docs/vehicle-double.md); the bridge streams, requests OFFBOARD and
# arms once the controller reports fresh odometry of the standing vehicle.
plant:
  ros__parameters:
    command:
      source: mavlink
    mavlink:
      autopilot: px4
      wait_for_client: false            # PX4 boots and streams at once
      ekf_ready_delay_s: 2.0            # shortened (a real PX4 takes a few seconds)
      ground_wait_s: 0.0                # no spool-up wait (PX4 COM_SPOOLUP_TIME 1 s): the vehicle
                                        # lifts on the controller's first command, whose time base
                                        # starts at the hand-over, as the direct run starts at t = 0
                                        # (`adaptive-smc sitl` flies the spool-up: mission.spool_s)
      thrust_max_n: 18.0                # the simulated propulsion: linear, 4 × 4.5 N
      thrust_model_factor: 0.0
mavlink_bridge:
  ros__parameters:
    autopilot: auto                     # detected from the double's HEARTBEAT (px4)
    setpoint: {rate_hz: 100.0, mode: attitude, command_timeout_s: 0.2, stale_action: stop}
    thrust: {hover_throttle: 0.436, max_thrust_n: 18.0, curve: linear}   # = the double's
    mocap: {enabled: true, message: odometry, frame: local_frd, rate_hz: 50.0}
    auto_engage: true
    auto_timeout_s: 60.0
    auto_retry_s: 0.5
controller:
  ros__parameters:
    engage:
      vehicle_state_topic: vehicle/state  # command only while the bridge has the vehicle: the
                                          # flight's time base starts at the hand-over
