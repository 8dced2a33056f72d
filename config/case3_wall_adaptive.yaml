# Flight case 3 of the paper (§IV.B, Figs. 7-8): close to the wall, NN-ADAPTIVE SMC.
# A ROS 2 params file: `ros2 run adaptive_smc plant --ros-args --params-file <this>` (and
# controller, recorder) or `adaptive-smc experiment --case <this>` / `adaptive-smc fly --case <this>`.
# Every parameter, its unit and range: docs/parameters.md. Omitted parameters keep their defaults.
experiment:
  ros__parameters:
    case_name: case3_wall_adaptive
    description: "near the wall, adaptive"
    duration_s: 80.0
plant:
  ros__parameters:
    initial_position_m: [0.0, 0.0, 0.25]     # start at the reference's first (lowest) point
    physics_rate_hz: 500.0
    sensor:
      rate_hz: 100.0                          # Vicon-like odometry
      position_noise_m: 0.0005
      delay_s: 0.0
    ground_effect:
      model: sanchez_cuevas
    wall:
      enabled: true
      point_m: [0.8, 0.0]                     # wall plane x = 0.8 m (rotor tip gap 0.42 m)
      normal: [-1.0, 0.0]
      suction_coefficient: 1.0                # assumed coefficients: docs/models.md
      inflow_coefficient: 0.03
    turbulence:
      enabled: true
controller:
  ros__parameters:
    formulation: paper                        # paper | cascaded (docs/control-law.md)
    adaptive: true
    # the paper: 40 Gaussian neurons on the velocity; plus a bias neuron (an integral of S)
    rbf: {n_neurons: 40, input: velocity, bias: true}
    adaptation:
      rate: [40.0, 40.0, 40.0, 10.0, 10.0, 2.0] # gamma per axis (x, y, z, roll, pitch, yaw)
      bias_rate: [3.0, 3.0, 6.0, 0.0, 0.0, 0.0]  # the bias neuron's gamma
      leakage: e_modification              # leak -sigma |S| gamma w: bounded, no steady bias
      sigma_modification: 0.25             # docs/control-law.md, "Adaptation law"
      weight_bound: [20.0, 20.0, 20.0, 100.0, 100.0, 50.0]
      # composite adaptation: also descend the prediction error of the measured acceleration,
      # filtered by (40/(p + 40))^4 (docs/control-law.md, "Composite adaptation")
      prediction_weight: [1.5, 1.5, 1.5, 0.0, 0.0, 0.0]   # kappa [s]; 0 = tracking error only
      prediction_filter_radps: 40.0
      prediction_filter_order: 4
    reference:
      kind: periodic_dip                      # up-and-down z, dips into ground effect every 15 s
      periodic_dip: {z_low_m: 0.25, z_high_m: 1.25, period_s: 15.0}
