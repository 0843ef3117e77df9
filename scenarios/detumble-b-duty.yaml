# Case B of Avanzini & Giulietti (JGCD 2012), Table 1 (as scenarios/detumble-b.yaml), with duty
# cycling as flown on small satellites: the magnetorquers are switched off for duty_off_s before
# each magnetometer sample, so that their field (the coupling C below, added to the measurement
# at the sample instant) does not corrupt it. The plant integrates the off window exactly (each
# tick split at the switching instant); detumble_ctrl runs the rate law from the magnetometer and
# gyro (inputs: sensors). Energy E counts the coils' off windows as zero.
# (a) baseline, (b) coupling without duty cycling, (c) this file: docs/detumbling-results.md.
scenario:
  description: 'Detumbling case B with coil-to-magnetometer coupling and 20 ms duty cycling (2 orbits, 0.2 s)'
  nodes:
    sim_clock: {package: gnc_sim, executable: sim_clock}
    attitude_plant: {package: attitude_plant, executable: attitude_plant}
    detumble_ctrl: {package: detumble_ctrl, executable: detumble_ctrl}
  record: [/attitude/state, /attitude/dipole_command, /attitude/magnetometer]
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
    # Ideal magnetometer and gyro except for the coupling: the field of the coils at a
    # magnetometer 0.4 m from them along +z_B, point-dipole approximation
    # C = (mu0 / 4 pi r^3) (3 z z^T - I) = 1.5625e-6 diag(-1, -1, 2) T per A m^2
    # (2 A m^2 on the z coil: 6.25 uT, 14-28 % of |b| on this orbit).
    magnetometer_sigma_t: 0.0
    magnetometer_bias_t: [0.0, 0.0, 0.0]
    magnetometer_coupling_t_per_am2: [-1.5625e-6, 0.0, 0.0, 0.0, -1.5625e-6, 0.0, 0.0, 0.0, 3.125e-6]
    gyro_sigma_radps: 0.0
    gyro_bias_radps: [0.0, 0.0, 0.0]
    # Coils off for 20 ms before each 0.2 s control instant: the sample is taken with them off
    # (10 % off). --set attitude_plant.duty_off_s=0.0 shows the coupling without duty cycling.
    duty_off_s: 0.02

detumble_ctrl:
  ros__parameters:
    law: rate_feedback
    gain_xi: initial                     # xi_m at t = 0 in eq. (30)
    gain_scale: 1.0                      # k_omega / k_omega_bar
    inputs: sensors                      # the law runs from /attitude/gyro + /attitude/magnetometer
