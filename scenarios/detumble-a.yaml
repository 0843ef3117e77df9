# Case A of Avanzini & Giulietti, "Magnetic Detumbling of a Rigid Spacecraft" (JGCD 2012),
# Table 1, through the full node graph: sim clock (lockstep) + attitude plant + detumble
# controller (rate feedback (14), gain (30), per-coil clipping at 2 A m^2).
# Orbit nearly in the geomagnetic equator: i = 11 deg (Table 1; the text's "orbit plane =
# geomagnetic equator" would need i = gamma_m = 11.44 deg), beta_m - raan = 0 and the start at
# the node, so xi_m(0) = 0.44 deg and b_O(0) ~ (0, -B0, 0) as the paper says. The Earth's rotation
# slowly opens xi_m; the paper: "more than five orbits are necessary" (Fig. 4, dashed).
# 10 orbits of 0.2 s ticks: ~293,000 ticks, about 12 minutes of wall time on this machine.
# Every parameter the paper leaves unstated is set here and written into results.json
# (figures.parameters).
scenario:
  description: 'Detumbling case A (Table 1): rate feedback, i = 11 deg, 10 orbits, 0.2 s control'
  nodes:
    sim_clock: {package: gnc_sim, executable: sim_clock}
    attitude_plant: {package: attitude_plant, executable: attitude_plant}
    detumble_ctrl: {package: detumble_ctrl, executable: detumble_ctrl}
  record: [/attitude/state, /attitude/dipole_command]
  figures: detumble_ctrl.figures:compute
  seed: 1

sim_clock:
  ros__parameters:
    mode: lockstep
    step_s: 0.2
    start_s: 0.0
    end_s: 58550.0                 # 10 orbits of 5855 s
    ack_timeout_s: 10.0
    participants: [attitude_plant, detumble_ctrl, recorder]

/**:
  ros__parameters:
    inertia_kgm2: [0.33, 0.37, 0.35]     # principal moments J1, J2, J3 [kg m^2]
    orbit_radius_m: 7021000.0            # r_c [m]
    orbit_period_s: 5855.0               # Table 1 [s]
    inclination_deg: 11.0                # Table 1, case A
    raan_deg: 0.0                        # unstated
    beta_m_deg: 0.0                      # unstated: beta_m = raan puts the orbit closest to the geomagnetic equator
    arg_lat0_deg: 0.0                    # unstated: start at the ascending node
    dipole_moment_tm3: 7.8379e+15        # M_earth = 7.8379e6 T km^3
    dipole_tilt_deg: 11.44               # gamma_m
    earth_rate_radps: 7.292115e-05       # unstated: IERS value
    neglect_field_rotation: false
    max_dipole_am2: 2.0                  # per coil
    saturation: clip                     # unstated: each coil clipped on its own
    control_period_s: 0.2                # the clock step: a command for every state

attitude_plant:
  ros__parameters:
    initial_rate_radps: [0.604, -0.760, -0.384]       # |h0| = 0.36995 kg m^2/s
    initial_quaternion: [-0.062, 0.925, -0.007, 0.375] # Q_BO (x, y, z, w), normalised
    step_angle_rad: 0.1
    max_step_s: 5.0

detumble_ctrl:
  ros__parameters:
    law: rate_feedback
    gain_xi: initial                     # xi_m at t = 0 in eq. (30) (0.44 deg here)
    gain_scale: 1.0
