# Case B of Avanzini & Giulietti, "Magnetic Detumbling of a Rigid Spacecraft" (JGCD 2012),
# Table 1, through the full node graph, with the plant's field the IGRF-14 (ppigrf) instead of the
# paper's tilted dipole: everything else is scenarios/detumble-b.yaml (same spacecraft, orbit,
# controller, 0.2 s control period). The controller still designs its gain (30) from the dipole
# parameters below (its onboard model); the plant simulates the IGRF at field_epoch_utc, with the
# ECI -> ECEF angle = GMST of the epoch + earth_rate_radps t (gnc_core/attitude/igrf.py), so
# beta_m_deg and the dipole constants are not used by the plant. Figures beside the dipole's:
# docs/detumbling-results.md ("Case B under the IGRF").
scenario:
  description: 'Detumbling case B (Table 1) in the IGRF-14 field (2025-01-01): rate feedback, i = 65 deg, 2 orbits, 0.2 s control'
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
    field_model: igrf                    # IGRF-14 via ppigrf (default: dipole)
    field_epoch_utc: '2025-01-01T00:00:00'  # t = 0 (UTC); IGRF-14 is valid 1900 to 2030
    igrf_table_step_s: 10.0              # IGRF tabulated along the orbit every 10 s, cubic in between

detumble_ctrl:
  ros__parameters:
    law: rate_feedback
    gain_xi: initial                     # xi_m at t = 0 in eq. (30)
    gain_scale: 1.0                      # k_omega / k_omega_bar
