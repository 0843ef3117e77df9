# The whole mission in one graph of real processes (the default of ./gnc run):
#   1. detumble: the servicer is released tumbling (the detumbling paper's case B body and rates,
#      rate feedback (14) with the gain (30), 2 A m^2 coils, 0.2 s control) in the field of the
#      tilted dipole evaluated at the orbit plant's servicer position;
#   2. rendezvous: once |omega| has stayed below mission_manager.rate_threshold_radps for dwell_s,
#      the mission manager starts the rendezvous phase on /mission/phase; guidance designs the
#      smooth 5-impulse reference online from the servicer and target states of that moment (least
#      Delta v within reference.max_transfer_time_s, perigees above 150 km) and flies it with the
#      NMPC (the project's best configuration: scenarios/rendezvous-best.yaml);
#   3. hold: after the velocity-matching impulse, a hold correction every hold.period_s keeps the
#      servicer at the target until the run ends.
# Orbits: the NMPC paper's example (servicer a = 7000 km, e = 0.05, argument of perigee -10 deg
# (the literal reading), theta_S(0) = 270 deg; target 7500 km circular, theta_T(0) = 0) in a
# plane of i = 65 deg (the detumbling paper's cases B/C) and Omega = 10 deg, so that the
# magnetorquers have the field variation they need; Cowell J2 truth with the seeded disturbance
# (10 % of J2). The release phase is a parameter: --set orbit_plant.target.true_anomaly_deg=...
scenario:
  description: 'The mission: released tumbling, detumble (case B body), online-designed NMPC rendezvous under J2, hold at the target'
  nodes:
    sim_clock: {package: gnc_sim, executable: sim_clock}
    orbit_plant: {package: orbit_plant, executable: orbit_plant}
    attitude_plant: {package: attitude_plant, executable: attitude_plant}
    detumble_ctrl: {package: detumble_ctrl, executable: detumble_ctrl}
    mission_manager: {package: gnc_mission, executable: mission_manager}
    guidance: {package: nmpc_guidance, executable: nmpc_guidance}
  record:
  - {topic: /mission/phase, type: gnc_msgs/msg/MissionPhase}
  - /attitude/state
  - /attitude/dipole_command
  - /servicer/orbit_state
  - /target/orbit_state
  - {topic: /servicer/impulse_command, type: gnc_msgs/msg/ImpulseCommand}
  - {topic: /servicer/applied_burn, type: gnc_msgs/msg/ImpulseCommand}        # the burns as the plant flies them
  - {topic: /guidance/status, type: gnc_msgs/msg/GuidanceStatus}
  - {topic: /guidance/timing, type: gnc_msgs/msg/GuidanceTiming, wall: true}   # wall-clock solve times, under wall/
  # The bag holds the recorded topics only: bagging every topic subscribes the attitude plant's
  # sensor topics (published only when read) and records /clock: the 0.2 s loop costs more (docs/mission-results.md)
  bag: recorded
  figures: gnc_mission.figures:compute
  summary: [t95_orbits, tF_orbits, detumbled_s, design_time_s, reference_delta_v_mps, reference_t_final_s,
            final_distance_m, final_relative_speed_mps, total_delta_v_mps, delta_v_overhead_mps, hold_max_distance_m,
            hold_within_radius]
  seed: 1
  startup_timeout_s: 40.0

sim_clock:
  ros__parameters:
    mode: lockstep
    step_s: 0.2
    start_s: 0.0
    end_s: 24000.0
    ack_timeout_s: 120.0             # the online design and the last horizon's GA run inside one tick
    startup_timeout_s: 60.0
    participants: [orbit_plant, attitude_plant, detumble_ctrl, mission_manager, guidance, recorder]

orbit_plant:
  ros__parameters:
    lockstep_period_s: 1.0               # the orbit loop: 1 s (the clock does not wait for it in between)
    spacecraft: [servicer, target]
    truth_model: cowell
    constants: standard
    integration_step_s: 5.0
    servicer:
      <<: &servicer_propulsion           # the servicer's propulsion: the plant's truth and guidance's onboard model
        thrust_n: 10000.0                # the NMPC paper's 10 kN
        mass_kg: 354.0                   # wet, at the start (what the paper's (24) implies)
        isp_s: 300.0                     # the paper's 300 s
        propellant_kg: 220.0             # ours: 2,858 m/s (orbit_plant README)
      initial_state: elements
      a_m: 7000000.0
      e: 0.05
      i_deg: 65.0
      raan_deg: 10.0
      argp_deg: -10.0
      true_anomaly_deg: 280.0
      disturbance_fraction_of_j2: 0.1
    target: {initial_state: elements, a_m: 7500000.0, e: 0.0, i_deg: 65.0, raan_deg: 10.0, argp_deg: 0.0,
             true_anomaly_deg: 0.0, disturbance_fraction_of_j2: 0.1}

attitude_plant:
  ros__parameters:
    <<: &spacecraft_attitude           # what the plant and the controller both need (the controller: its onboard model)
      inertia_kgm2: [0.33, 0.37, 0.35]   # case B principal moments J1, J2, J3 [kg m^2]
      orbit_radius_m: 7000000.0          # the controller's gain (30) and the plant's unused circular orbit
      orbit_period_s: 0.0                # Keplerian period of orbit_radius_m
      inclination_deg: 65.0
      raan_deg: 10.0
      beta_m_deg: 0.0
      arg_lat0_deg: 0.0
      dipole_moment_tm3: 7.8379e+15      # M_earth = 7.8379e6 T km^3
      dipole_tilt_deg: 11.44
      earth_rate_radps: 7.292115e-05
      max_dipole_am2: 2.0                # per coil
      saturation: clip
      control_period_s: 0.2
      control_period_after_detumble_s: 1.0   # rate damping at 1 s once the rendezvous begins (plant and controller then work at 1 s ticks)
    orbit_source: orbit_state            # the field at the orbit plant's servicer position
    orbit_state_topic: /servicer/orbit_state
    orbit_state_period_s: 1.0            # the orbit plant's period; two-body prediction in between
    orbit_constants: standard
    initial_rate_radps: [0.604, -0.760, -0.384]        # case B: |omega0| = 1.04 rad/s
    initial_quaternion: [-0.062, 0.925, -0.007, 0.375]
    step_angle_rad: 0.1
    max_step_s: 5.0

detumble_ctrl:
  ros__parameters:
    <<: *spacecraft_attitude
    law: rate_feedback
    gain_xi: initial
    gain_scale: 1.0

mission_manager:
  ros__parameters:
    lockstep_period_s: 1.0               # decides on the attitude state of every 1 s tick
    rate_threshold_radps: 0.001          # "rates under control": |omega| below this ...
    dwell_s: 300.0                       # ... for this long

guidance:
  ros__parameters:
    lockstep_period_s: 1.0               # the orbit loop
    process_model: first_order
    constants: standard
    burn_duration_s: 30.0
    u_max_mps2: 40.0
    propulsion: *servicer_propulsion     # the onboard model: each impulse is also bounded by what it can fly
    correction_bound_mps: 100.0
    final_horizon_factors: [0.5, 2.0]
    ga:
      horizon: {population: 20, generations: 30}
      final: {population: 50, generations: 40}
      crossover_rate: 0.8
      mutation_base: 0.3
      stall_generations: 50
    polish: true
    weights:
      tracking:
        Q: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
        R: [10.0, 10.0, 10.0]
      final:
        Q: [0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
        R: [0.1, 0.1, 0.1]
        H: [1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0]
    reference: {source: online, max_transfer_time_s: 12000.0, n_impulses: 5, floor_altitude_m: 150000.0}
    design_delay_s: 1.0
    hold: {period_s: 300.0, offset_rtn_m: [0.0, 0.0, 0.0], radius_m: 100.0}
    state_timeout_s: 20.0
    decision_lead_s: 1.0
    midcourse_corrections: 4             # the last horizon here is ~5,700 s (rendezvous-best: ~2,900 s): with 2
                                         # re-solves the last is 1,600 s before t_N and the arrival misses by 246 m,
                                         # with 4: 40 m (+60 m/s), with 6: 36 m (+78 m/s) (docs/mission-results.md)
