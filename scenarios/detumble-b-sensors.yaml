# Case B of Avanzini & Giulietti (JGCD 2012), Table 1 (as scenarios/detumble-b.yaml), with the
# rate law (14) fed from sensors instead of the truth: a three-axis magnetometer (white noise,
# constant bias) and a rate gyro (white noise, constant bias), measured by the attitude plant every
# tick and published on /attitude/magnetometer (sensor_msgs/MagneticField) and /attitude/gyro
# (sensor_msgs/Imu) with their covariances; detumble_ctrl (inputs: sensors) uses them at each
# control instant. Same seed, same numbers (and the same as gnc_core.detumble.simulate with
# sensors=SensorConfig(...) and seed=1: tests/test_attitude_sensors_graph.py).
# What noise and bias cost in t95/tF and the residual rate: docs/detumbling-results.md.
scenario:
  description: 'Detumbling case B, rate law fed from a noisy, biased magnetometer and rate gyro (2 orbits, 0.2 s)'
  nodes:
    sim_clock: {package: gnc_sim, executable: sim_clock}
    attitude_plant: {package: attitude_plant, executable: attitude_plant}
    detumble_ctrl: {package: detumble_ctrl, executable: detumble_ctrl}
  record: [/attitude/state, /attitude/dipole_command, /attitude/magnetometer, /attitude/gyro]
  figures: detumble_ctrl.figures:compute
  seed: 1

sim_clock:
  ros__parameters:
    mode: lockstep
    step_s: 0.2
    start_s: 0.0
    end_s: 11710.0                 # 2 orbits of 5855 s
    ack_timeout_s: 10.0
    participants: [attitude_plant, detumble_ctrl, recorder]

# Shared by the plant and the controller (each reads what it needs).
/**:
  ros__parameters:
    inertia_kgm2: [0.33, 0.37, 0.35]     # principal moments J1, J2, J3 [kg m^2]
    orbit_radius_m: 7021000.0            # r_c [m] (650 km altitude)
    orbit_period_s: 5855.0               # Table 1 [s]
    inclination_deg: 65.0
    raan_deg: 0.0                        # unstated
    beta_m_deg: 0.0                      # unstated
    arg_lat0_deg: 0.0                    # unstated: start at the ascending node
    dipole_moment_tm3: 7.8379e+15        # M_earth = 7.8379e6 T km^3
    dipole_tilt_deg: 11.44               # gamma_m
    earth_rate_radps: 7.292115e-05       # unstated: IERS value
    max_dipole_am2: 2.0                  # per coil
    saturation: clip                     # unstated: each coil clipped on its own
    control_period_s: 0.2                # the clock step: a command for every state

attitude_plant:
  ros__parameters:
    initial_rate_radps: [0.604, -0.760, -0.384]       # |h0| = 0.36995 kg m^2/s
    initial_quaternion: [-0.062, 0.925, -0.007, 0.375] # Q_BO (x, y, z, w), normalised
    step_angle_rad: 0.1                  # RK4 sub-step: 0.1 rad of rotation, at most max_step_s
    max_step_s: 5.0
    # Sensors (gnc_core.attitude.sensors; noise from the named streams magnetometer_noise and
    # gyro_noise of the seed; one sample per tick = per control instant). Figures of a typical
    # small-satellite fit, see docs/detumbling-results.md:
    magnetometer_sigma_t: 1.0e-7                       # 100 nT per axis (AMR/magneto-inductive class)
    magnetometer_bias_t: [1.0e-6, -1.0e-6, 1.0e-6]    # 1 uT per axis residual hard-iron bias
    magnetometer_coupling_t_per_am2: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    gyro_sigma_radps: 1.0e-4                           # 0.0057 deg/s per axis at 5 Hz (MEMS)
    gyro_bias_radps: [2.0e-5, -2.0e-5, 2.0e-5]        # ~4 deg/h per axis residual (calibrated MEMS)
    duty_off_s: 0.0

detumble_ctrl:
  ros__parameters:
    law: rate_feedback
    gain_xi: initial                     # xi_m at t = 0 in eq. (30)
    gain_scale: 1.0                      # k_omega / k_omega_bar
    inputs: sensors                      # the law runs from /attitude/gyro + /attitude/magnetometer
