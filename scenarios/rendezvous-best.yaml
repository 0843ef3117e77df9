# The rendezvous scenario (scenarios/rendezvous.yaml) with the guidance options that go beyond the paper
# (each a parameter of the same node; the graph, plant, reference and seeds are the same):
# - process_model first_order: mean secular + the full corrected first-order map (the paper's model
#   omits the short-periodic terms, so its mean state inferred from the osculating feedback is off
#   by kilometres in a);
# - a short GA followed by a Levenberg-Marquardt polish of the GA's best (lower cost, ~1/4 the time);
# - decision_lead_s 1.0: each decision at the tick before its burn, which then starts exactly at
#   t_i - 15 s (the plant splits its integration there) instead of up to a tick late;
# - midcourse_corrections 2: the last horizon's free-final-time problem (31) re-solved from the
#   feedback at 1/3 and 2/3 of it, each a small correction burn;
# - weights.final.H = 1000 I instead of the paper's 10 I: the terminal soft constraint dominates the
#   last horizon's tracking term (Q = 0.01 I) still more, so the servicer stops paying to follow the
#   two-body reference X_d (which the J2 flight cannot follow for free) on its way to the target.
#   Over seeds 1-10: median miss 36 m and median Delta v overhead 62 m/s, against 49 m and 125 m/s with
#   H = 10 I (docs/rendezvous-results.md).
scenario:
  description: 'NMPC rendezvous, beyond the paper: first-order model, short GA + polish, exact burn times, 2 mid-course
    re-solves, terminal weight H = 1000'
  nodes:
    sim_clock: {package: gnc_sim, executable: sim_clock}
    orbit_plant: {package: orbit_plant, executable: orbit_plant}
    guidance: {package: nmpc_guidance, executable: nmpc_guidance}
  record:
  - /servicer/orbit_state
  - /target/orbit_state
  - {topic: /servicer/impulse_command, type: gnc_msgs/msg/ImpulseCommand}
  - {topic: /guidance/status, type: gnc_msgs/msg/GuidanceStatus}
  - {topic: /guidance/timing, type: gnc_msgs/msg/GuidanceTiming, wall: true}   # wall-clock solve times, under wall/
  figures: nmpc_guidance.figures:compute
  seed: 1
  startup_timeout_s: 40.0
sim_clock:
  ros__parameters:
    mode: lockstep
    step_s: 1.0
    start_s: 0.0
    end_s: 10000.0
    ack_timeout_s: 120.0
    startup_timeout_s: 60.0
    participants: [orbit_plant, guidance, recorder]
orbit_plant:
  ros__parameters:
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
      initial_state: paper_example
      disturbance_fraction_of_j2: 0.1
    target: {initial_state: paper_example, disturbance_fraction_of_j2: 0.1}
guidance:
  ros__parameters:
    process_model: first_order
    constants: standard
    burn_duration_s: 30.0
    u_max_mps2: 40.0
    propulsion: *servicer_propulsion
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
    reference: {source: paper_example, transfer_time_s: 9000.0, n_impulses: 5, floor_altitude_m: 150000.0}
    state_timeout_s: 20.0
    decision_lead_s: 1.0
    midcourse_corrections: 2
