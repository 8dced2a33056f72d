# The vehicle double as a stand-in for PX4 SITL in test_sitl_double.py: a quadrotor standing on
# its gear in open space, a simulated PX4 that boots at once and gets its position from its own
# (simulated) GPS 1 s after boot — no mocap — like SIH. Shortened delays.
plant:
  ros__parameters:
    initial_position_m: [0.0, 0.0, 0.1]
    ground_contact: {enabled: true, gear_height_m: 0.1}
    turbulence: {enabled: false}
    wall: {enabled: false}
    clock: {mode: wall}
    lockstep: false
    command:
      source: mavlink
    mavlink:
      autopilot: px4
      wait_for_client: false
      ekf_ready_delay_s: 1.0
      gps_position_delay_s: 1.0
      ground_wait_s: 1.0
      thrust_max_n: 18.0
      thrust_model_factor: 0.0
