# The paper's Section 4 gains read literally (sigma1 = sigma2 = 30 N, sigma3 = 5 N*m), v = 1:
# far below what (8)-(10) need, and the heading drifts away (docs/paper/results.md).
name: paper_newton
description: Section 4 exactly (v = 1), sigma read literally in newtons; violates (8)-(10)
robot:
  base_mass: 20.0            # m0, kg (the paper's "m = 20 kg")
  yaw_inertia: 0.301         # Iz, kg*m^2
  wheel_radius: 0.08         # R, m
  wheel_distance: 0.2125     # L, m
  gear_ratio: 14.0           # n
  mu_traction: 0.38          # mu_T
  mu_lateral: 0.21           # mu_F
  armature_resistance: 1.11  # Ra, ohm
  torque_constant: 0.0364    # k2, N*m/A
  back_emf_constant: 0.0363  # k3, V*s
  rotor_inertia: 7.07e-06    # J0, kg*m^2
  coefficient_model: printed # printed factors of (2); n_wheel for the 3-wheel derivation
wheels:
  count: 3
  first_wheel_angle: 0.0     # theta0, rad
  torque_limit: 20.0         # N*m per wheel shaft (not reached on circle (26))
uncertainty:
  delta_mass_bound: 5.0      # dm0, kg
  delta_inertia_bound: 0.1   # dI0, kg*m^2
plant:
  delta_mass: 0.0            # true dm of the simulated robot, kg
  delta_inertia: 0.0         # true dI, kg*m^2
gains:
  v: 1.0
  mu_translation: 3.5        # mu1, s
  mu_rotation: 2.0           # mu2, s
  sigma: [30.0, 30.0, 5.0]
  sigma_unit: newton         # literal reading: 30 N, 30 N, 5 N*m
theorem:
  delta_translation: 1.0     # delta1 of (12)
  delta_rotation: 1.0        # delta2 of (12)
reference:
  type: circle               # (26)
  radius: 0.5                # r, m
  omega: 0.8                 # rad/s
  yaw_rate: 0.5235987755982988  # varpi = pi/6 rad/s
  initial_yaw: 0.0
  centre: [0.0, 0.0]
simulation:
  control_rate: 1000.0       # Hz
  integration_substep: 0.001 # s
  duration: 60.0             # s
  initial_error: [0.3, -0.2, 0.3]
  initial_velocity_error: [0.0, 0.0, 0.0]
  seed: 0
  metrics_window: 10.0       # s
