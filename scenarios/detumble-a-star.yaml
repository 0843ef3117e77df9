# Case A* of Avanzini & Giulietti, "Magnetic Detumbling of a Rigid Spacecraft" (JGCD 2012):
# case A's data (Table 1) with the field's rotation neglected (Omega = 0 in the paper's words):
# the plant freezes b_O at its t = 0 value and takes the orbit frame as inertial, so b is fixed in
# inertial space and the rate law cannot remove the angular momentum along it. Expected: a pure
# spin about e2 (maximum inertia) at J2 w2 = b_hat^T (I w0). The paper prints 0.41 rad/s; its own
# formula with Table 1 gives ~0.835 rad/s (../shared/notes/paper-errata.md; docs/detumbling-results.md).
# 2 orbits of 0.2 s ticks (the spin is reached in well under one orbit).
scenario:
  description: 'Detumbling case A* (Table 1, field frozen): rate feedback, i = 11 deg, 2 orbits, 0.2 s control'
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
    end_s: 11710.0                 # 2 orbits of 5855 s
    ack_timeout_s: 10.0
    participants: [attitude_plant, detumble_ctrl, recorder]

/**:
  ros__parameters:
    inertia_kgm2: [0.33, 0.37, 0.35]
    orbit_radius_m: 7021000.0
    orbit_period_s: 5855.0
    inclination_deg: 11.0                # case A's orbit
    raan_deg: 0.0                        # unstated
    beta_m_deg: 0.0                      # unstated
    arg_lat0_deg: 0.0                    # unstated
    dipole_moment_tm3: 7.8379e+15
    dipole_tilt_deg: 11.44
    earth_rate_radps: 7.292115e-05
    neglect_field_rotation: true         # case A*: b_O frozen, orbit frame inertial
    max_dipole_am2: 2.0
    saturation: clip
    control_period_s: 0.2

attitude_plant:
  ros__parameters:
    initial_rate_radps: [0.604, -0.760, -0.384]
    initial_quaternion: [-0.062, 0.925, -0.007, 0.375]
    step_angle_rad: 0.1
    max_step_s: 5.0

detumble_ctrl:
  ros__parameters:
    law: rate_feedback
    gain_xi: initial                     # same gain as case A (computed with the real orbit rate)
    gain_scale: 1.0
