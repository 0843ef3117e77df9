# Case C of Avanzini & Giulietti, "Magnetic Detumbling of a Rigid Spacecraft" (JGCD 2012),
# Table 1: a pure spin of 1 rad/s about e1 with e1 along the local field b at t = 0 ("the unwanted
# situation"), i = 65 deg. The paper gives no field geometry; this one is solved so that b_B(0) is
# along +e1 with the printed (normalised) quaternion: beta'_m = beta_m - raan = 87.1416 deg and a
# start 0.1003 orbit (36.1012 deg) after the node (gnc_core.detumble.paper_cases.case_c_geometry;
# the errata found the same). Expected: a horizontal tangent of |omega| at t = 0 (Fig. 4,
# dash-dotted), then a detumbling close to case B's.
# 3 orbits of 0.2 s ticks.
scenario:
  description: 'Detumbling case C (Table 1): spin along b at t = 0, rate feedback, i = 65 deg, 3 orbits, 0.2 s control'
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
    end_s: 17565.0                 # 3 orbits of 5855 s
    ack_timeout_s: 10.0
    participants: [attitude_plant, detumble_ctrl, recorder]

/**:
  ros__parameters:
    inertia_kgm2: [0.33, 0.37, 0.35]
    orbit_radius_m: 7021000.0
    orbit_period_s: 5855.0
    inclination_deg: 65.0                # Table 1, cases B and C
    raan_deg: 0.0                        # unstated
    beta_m_deg: 87.14155086017145        # unstated: chosen so that b_B(0) is along e1
    arg_lat0_deg: 36.1011803502682       # unstated: 0.1003 orbit after the node, same reason
    dipole_moment_tm3: 7.8379e+15
    dipole_tilt_deg: 11.44
    earth_rate_radps: 7.292115e-05
    neglect_field_rotation: false
    max_dipole_am2: 2.0
    saturation: clip
    control_period_s: 0.2

attitude_plant:
  ros__parameters:
    initial_rate_radps: [1.0, 0.0, 0.0]
    initial_quaternion: [0.525, -0.514, 0.206, 0.646] # Q_BO (x, y, z, w), |Q| = 0.99979, normalised
    step_angle_rad: 0.1
    max_step_s: 5.0

detumble_ctrl:
  ros__parameters:
    law: rate_feedback
    gain_xi: initial
    gain_scale: 1.0
