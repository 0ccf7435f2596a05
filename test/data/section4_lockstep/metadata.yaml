rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    omni_relay_controller.command: record /odom /reference /wheel_torques 
      /controller_state /clock -o /tmp/tmpax0qyw8t/section4_lockstep 
      --discovery-timeout 30 --compression zstd --metadata 
      generator=test/data/make_section4_bag.py (real nodes, lockstep, record 
      over DDS) --config config/default.yaml
    omni_relay_controller.config_path: /work/main/config/default.yaml
    omni_relay_controller.config_yaml: "# Default configuration: Section 4 of the
      paper with the relay amplitudes read as motor\n# volts and v = 1.05 (> 1, as
      Theorem 1 requires). check_gains passes it; every tool\n# uses it when --config
      is omitted (it equals the dataclass defaults; a test checks).\nname: default\n\
      description: Section 4 robot and circle (26); sigma read in volts; v = 1.05
      so Theorem 1 holds\nrobot:\n  base_mass: 20.0            # m0, kg (the paper's
      \"m = 20 kg\")\n  yaw_inertia: 0.301         # Iz, kg*m^2\n  wheel_radius: 0.08\
      \         # R, m\n  wheel_distance: 0.2125     # L, m\n  gear_ratio: 14.0  \
      \         # n\n  mu_traction: 0.38          # mu_T\n  mu_lateral: 0.21     \
      \      # mu_F\n  armature_resistance: 1.11  # Ra, ohm\n  torque_constant: 0.0364\
      \    # k2, N*m/A\n  back_emf_constant: 0.0363  # k3, V*s\n  rotor_inertia: 7.07e-06\
      \    # J0, kg*m^2\n  coefficient_model: printed # printed factors of (2); n_wheel
      for the 3-wheel derivation\nwheels:\n  count: 3\n  first_wheel_angle: 0.0  \
      \   # theta0, rad\n  torque_limit: 20.0         # N*m per wheel shaft (not reached
      on circle (26))\nuncertainty:\n  delta_mass_bound: 5.0      # dm0, kg\n  delta_inertia_bound:
      0.1   # dI0, kg*m^2\nplant:\n  delta_mass: 0.0            # true dm of the simulated
      robot, kg\n  delta_inertia: 0.0         # true dI, kg*m^2\ngains:\n  v: 1.05\n\
      \  mu_translation: 3.5        # mu1, s\n  mu_rotation: 2.0           # mu2,
      s\n  sigma: [30.0, 30.0, 5.0]\n  sigma_unit: volt           # times kappa =
      n*k2/(R*Ra) = 5.739 N/V\ntheorem:\n  delta_translation: 1.0     # delta1 of
      (12)\n  delta_rotation: 1.0        # delta2 of (12)\nreference:\n  type: circle\
      \               # (26)\n  radius: 0.5                # r, m\n  omega: 0.8  \
      \               # rad/s\n  yaw_rate: 0.5235987755982988  # varpi = pi/6 rad/s\n\
      \  initial_yaw: 0.0\n  centre: [0.0, 0.0]\nsimulation:\n  control_rate: 1000.0\
      \       # Hz\n  integration_substep: 0.001 # s\n  duration: 60.0           \
      \  # s\n  initial_error: [0.3, -0.2, 0.3]\n  initial_velocity_error: [0.0, 0.0,
      0.0]\n  seed: 0\n  metrics_window: 10.0       # s\n"
    omni_relay_controller.generator: test/data/make_section4_bag.py (real nodes,
      lockstep, record over DDS)
    omni_relay_controller.git_commit: 
      46d4e08ba8b0dbc33e226ac0c67fea70bcb4a016+dirty
    omni_relay_controller.package_version: 0.1.0
    omni_relay_controller.recorded_at_unix_ns: '1797161572755988030'
    omni_relay_controller.rosbags_version: 0.11.9
  duration:
    nanoseconds: 6575482630
  files:
  - duration:
      nanoseconds: 6575482630
    message_count: 6202
    path: section4_lockstep.mcap
    starting_time:
      nanoseconds_since_epoch: 1797161573349221999
  message_count: 6202
  relative_file_paths:
  - section4_lockstep.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1797161573349221999
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 200
    topic_metadata:
      name: /clock
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  - message_count: 2000
    topic_metadata:
      name: /controller_state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  - message_count: 2000
    topic_metadata:
      name: /odom
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 2
    topic_metadata:
      name: /reference
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: trajectory_msgs/msg/MultiDOFJointTrajectory
      type_description_hash: 
        RIHS01_3a18fd095292a65cfde8833c72985a30af981f3ec44494655c6267262b443a4a
  - message_count: 2000
    topic_metadata:
      name: /wheel_torques
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  version: 9
