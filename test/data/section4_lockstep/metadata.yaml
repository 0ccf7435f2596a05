rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 10735512315
  starting_time:
    nanoseconds_since_epoch: 1797510045562744717
  message_count: 6202
  topics_with_message_count:
  - topic_metadata:
      name: /clock
      type: rosgraph_msgs/msg/Clock
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
    message_count: 200
  - topic_metadata:
      name: /controller_state
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
    message_count: 2000
  - topic_metadata:
      name: /odom
      type: nav_msgs/msg/Odometry
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
    message_count: 2000
  - topic_metadata:
      name: /reference
      type: trajectory_msgs/msg/MultiDOFJointTrajectory
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: transient_local
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_3a18fd095292a65cfde8833c72985a30af981f3ec44494655c6267262b443a4a
    message_count: 2
  - topic_metadata:
      name: /wheel_torques
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 2000
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - section4_lockstep.mcap
  files:
  - path: section4_lockstep.mcap
    starting_time:
      nanoseconds_since_epoch: 1797510045562744717
    duration:
      nanoseconds: 10735512315
    message_count: 6202
  custom_data:
    omni_relay_controller.command: record /odom /reference /wheel_torques /controller_state /clock -o /tmp/tmp9l_cc7cr/section4_lockstep --discovery-timeout 30 --compression zstd --metadata generator=test/data/make_section4_bag.py (real nodes, lockstep, record over DDS) --config config/default.yaml --controller-wait 30
    omni_relay_controller.config_node: /controller
    omni_relay_controller.config_node_config_file: ''
    omni_relay_controller.config_path: /work/main/config/default.yaml
    omni_relay_controller.config_sections_from_node: robot, wheels, uncertainty, gains, theorem, reference, law
    omni_relay_controller.config_source: node /controller (its parameters; --config config/default.yaml matches them)
    omni_relay_controller.config_yaml: "# The parameters of /controller (robot, wheels, uncertainty, gains, theorem, reference, law); plant, simulation from --config config/default.yaml.\nname: default\ndescription: Section 4 robot and circle (26); sigma read in volts; v = 1.05 so Theorem\n  1 holds\nrobot:\n  base_mass: 20.0\n  yaw_inertia: 0.301\n  wheel_radius: 0.08\n  wheel_distance: 0.2125\n  gear_ratio: 14.0\n  mu_traction: 0.38\n  mu_lateral: 0.21\n  armature_resistance: 1.11\n  torque_constant: 0.0364\n  back_emf_constant: 0.0363\n  rotor_inertia: 7.07e-06\n  coefficient_model: printed\nwheels:\n  count: 3\n  first_wheel_angle: 0.0\n  torque_limit: 20.0\nuncertainty:\n  delta_mass_bound: 5.0\n  delta_inertia_bound: 0.1\nplant:\n  delta_mass: 0.0\n  delta_inertia: 0.0\n  odometry_noise:\n  - 0.0\n  - 0.0\n  - 0.0\n  - 0.0\n  measurement_delay: 0.0\n  actuator_lag: 0.0\n  coulomb_friction: 0.0\n  coulomb_speed: 0.05\n  engine: model2\n  wheel_model: rollers\n  floor_friction: 1.0\n  physics_step: 0.001\ngains:\n  v: 1.05\n  mu_translation: 3.5\n  mu_rotation: 2.0\n  sigma:\n  - 30.0\n  - 30.0\n  - 5.0\n  sigma_unit: volt\ntheorem:\n  delta_translation: 1.0\n  delta_rotation: 1.0\nreference:\n  type: circle\n  radius: 0.5\n  omega: 0.8\n  yaw_rate: 0.5235987755982988\n  initial_yaw: 0.0\n  centre:\n  - 0.0\n  - 0.0\nsimulation:\n  control_rate: 1000.0\n  integration_substep: 0.001\n  duration: 60.0\n  initial_error:\n  - 0.3\n  - -0.2\n  - 0.3\n  initial_velocity_error:\n  - 0.0\n  - 0.0\n  - 0.0\n  seed: 0\n  metrics_window: 10.0\nlaw:\n  name: relay\n  control_rate: 1000.0\n  boundary_layer_width:\n  - 0.05\n  - 0.25\n  feedforward_sigma:\n  - 60.0\n  - 60.0\n  - 2.0\n  super_twisting_k1:\n  - 100.0\n  - 5.0\n  super_twisting_k2:\n  - 600.0\n  - 25.0\n  pd_stiffness:\n  - 100.0\n  - 100.0\n  pd_damping:\n  - 20.0\n  - 20.0\n"
    omni_relay_controller.generator: test/data/make_section4_bag.py (real nodes, lockstep, record over DDS)
    omni_relay_controller.git_commit: bcbe9b7756850ca0b13c329a1404437d9337281b+dirty
    omni_relay_controller.machine.cpu_model: AMD EPYC
    omni_relay_controller.machine.libc: glibc 2.36
    omni_relay_controller.machine.machine: x86_64
    omni_relay_controller.machine.numpy_simd_baseline: X86_V2
    omni_relay_controller.machine.numpy_simd_found: X86_V3
    omni_relay_controller.machine.numpy_simd_not_found: X86_V4 AVX512_ICL AVX512_SPR
    omni_relay_controller.machine.numpy_version: 2.4.6
    omni_relay_controller.machine.python_version: 3.11.7
    omni_relay_controller.machine.rclpy_version: 7.1.5
    omni_relay_controller.package_version: 0.1.0
    omni_relay_controller.recorded_at_unix_ns: '1797510041695841022'
    omni_relay_controller.rosbags_version: 0.11.9
  ros_distro: jazzy
