# Case B of Avanzini & Giulietti, "Magnetic Detumbling of a Rigid Spacecraft" (JGCD 2012),
# Table 1, through the full node graph: sim clock (lockstep) + attitude plant + detumble
# controller (rate feedback (14), gain (30), per-coil clipping at 2 A m^2).
# Paper: stopped (|omega| < 1e-4 rad/s) in a little more than one orbit; the errata's recomputation
# (../shared/notes/paper-errata.md) and gnc_core.detumble.simulate give t_F ~ 1.48 orbits with
# continuous control. The graph samples the law every 0.2 s (zero-order hold): +1.4 % in t_F
# against continuous control (1 s sampling would cost +11.5 %).
# Every parameter the paper leaves unstated is set here and written into results.json
# (figures.parameters): beta_m, the node's right ascension, the initial orbit phase, how
# saturation is applied, the control period, which xi_m enters the gain.
scenario:
  description: 'Detumbling case B (Table 1): rate feedback, i = 65 deg, 2 orbits, 0.2 s control'
  nodes:
    sim_clock: {package: gnc_sim, executable: sim_clock}
    attitude_plant: {package: attitude_plant, executable: attitude_plant}
    detumble_ctrl: {package: detumble_ctrl, executable: detumble_ctrl}
  record: [/attitude/state, /attitude/dipole_command]   # add /attitude/applied_dipole to record what the plant applied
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

detumble_ctrl:
  ros__parameters:
    law: rate_feedback
    gain_xi: initial                     # xi_m at t = 0 in eq. (30)
    gain_scale: 1.0                      # k_omega / k_omega_bar
