# ROS parameters of the sim executable (controller, plant, reference),
# generated from config/paper_newton.yaml by `python -m omni_msgs_config.ros.params_files`;
# do not edit (regenerate).
# Use: --ros-args --params-file THIS_FILE (same values as
# -p config_file:=config/paper_newton.yaml).
/**/controller:
  ros__parameters:
    robot:
      base_mass: 20.0
      yaw_inertia: 0.301
      wheel_radius: 0.08
      wheel_distance: 0.2125
      gear_ratio: 14.0
      mu_traction: 0.38
      mu_lateral: 0.21
      armature_resistance: 1.11
      torque_constant: 0.0364
      back_emf_constant: 0.0363
      rotor_inertia: 7.07e-06
      coefficient_model: printed
    wheels:
      count: 3
      first_wheel_angle: 0.0
      torque_limit: 20.0
    uncertainty:
      delta_mass_bound: 5.0
      delta_inertia_bound: 0.1
    gains:
      v: 1.0
      mu_translation: 3.5
      mu_rotation: 2.0
      sigma: [30.0, 30.0, 5.0]
      sigma_unit: newton
    theorem:
      delta_translation: 1.0
      delta_rotation: 1.0
    reference:
      type: circle
      radius: 0.5
      omega: 0.8
      yaw_rate: 0.5235987755982988
      initial_yaw: 0.0
      centre: [0.0, 0.0]
    law:
      name: relay
      boundary_layer_width: [0.05, 0.25]
      feedforward_sigma: [60.0, 60.0, 2.0]
      super_twisting_k1: [100.0, 5.0]
      super_twisting_k2: [600.0, 25.0]
      pd_stiffness: [100.0, 100.0]
      pd_damping: [20.0, 20.0]
/**/plant:
  ros__parameters:
    robot:
      base_mass: 20.0
      yaw_inertia: 0.301
      wheel_radius: 0.08
      wheel_distance: 0.2125
      gear_ratio: 14.0
      mu_traction: 0.38
      mu_lateral: 0.21
      armature_resistance: 1.11
      torque_constant: 0.0364
      back_emf_constant: 0.0363
      rotor_inertia: 7.07e-06
      coefficient_model: printed
    wheels:
      count: 3
      first_wheel_angle: 0.0
      torque_limit: 20.0
    plant:
      delta_mass: 0.0
      delta_inertia: 0.0
      odometry_noise: [0.0, 0.0, 0.0, 0.0]
      measurement_delay: 0.0
      actuator_lag: 0.0
      coulomb_friction: 0.0
      coulomb_speed: 0.05
      engine: model2
      wheel_model: rollers
      floor_friction: 1.0
      physics_step: 0.001
    simulation:
      control_rate: 1000.0
      integration_substep: 0.001
      duration: 60.0
      initial_error: [0.3, -0.2, 0.3]
      initial_velocity_error: [0.0, 0.0, 0.0]
      seed: 0
      metrics_window: 10.0
    reference:
      type: circle
      radius: 0.5
      omega: 0.8
      yaw_rate: 0.5235987755982988
      initial_yaw: 0.0
      centre: [0.0, 0.0]
/**/reference:
  ros__parameters:
    reference:
      type: circle
      radius: 0.5
      omega: 0.8
      yaw_rate: 0.5235987755982988
      initial_yaw: 0.0
      centre: [0.0, 0.0]
