# The NMPC paper's rendezvous example (Section 5) through the node graph: sim clock, orbit plant
# (servicer and target, Cowell J2 truth, the paper's bounded random acceleration at 0.1 of J2,
# seeded) and the NMPC guidance node with the paper's process model (25) (mean secular + long-periodic
# terms), its GA settings (Sec. 4.3) and its weights (Sec. 5), tracking the designed 5-impulse
# reference (least Delta v for a 9,000 s transfer, perigees above 150 km; Table 1 cannot be flown,
# see ../shared/notes/paper-errata.md). 1 s ticks; each burn (30 s) starts at the tick at or after
# t_i - 15 s. Figures: nmpc_guidance.figures (final distance and relative speed at the end of the
# last burn, total Delta v and overhead over the reference, t_N, solve time per horizon, a Table 2,
# plots).
#
# One departure from Algorithm 1, and why: the perigee floor makes the designed reference's last
# horizon 2,943 s long against the paper's 1,327 s, and the paper's model mispredicts the
# servicer-target separation by ~5 km over 1,327 s but ~13 km over 2,943 s (docs/rendezvous-results.md).
# midcourse_corrections: 1 re-solves the free-final-time problem (31) once, halfway, so that no
# prediction spans more than about the paper's last horizon. Algorithm 1 exactly as printed:
#   ./gnc run rendezvous --set guidance.midcourse_corrections=0
# The better process model (same node, an option): --set guidance.process_model=first_order, or the
# scenario rendezvous-best.
scenario:
  description: 'NMPC rendezvous of the paper example: orbit plant (Cowell J2 + disturbance), GA-NMPC with the paper model'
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
    ack_timeout_s: 120.0            # a GA solve parks guidance's tick (a few s; the cowell model longer)
    startup_timeout_s: 60.0         # guidance designs the reference at start-up (~3 s)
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
    target:
      initial_state: paper_example
      disturbance_fraction_of_j2: 0.1

guidance:
  ros__parameters:
    process_model: paper            # the paper's (25); or first_order (the full first-order map) or cowell
    constants: standard
    burn_duration_s: 30.0
    u_max_mps2: 40.0                # the paper's bound; the onboard model below bounds each impulse too
    propulsion: *servicer_propulsion
    correction_bound_mps: 100.0
    final_horizon_factors: [0.5, 2.0]
    ga:
      horizon: {population: 20, generations: 100}   # the paper's Z/D before the last horizon
      final: {population: 100, generations: 200}    # and in the last
      crossover_rate: 0.8
      mutation_base: 0.3
      stall_generations: 50
    polish: false
    weights:                        # the paper's units (km, km/s, km/s^2), Sec. 5
      tracking: {Q: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0], R: [10.0, 10.0, 10.0]}
      final: {Q: [0.01, 0.01, 0.01, 0.01, 0.01, 0.01], R: [0.1, 0.1, 0.1], H: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0]}
    reference:
      source: paper_example
      transfer_time_s: 9000.0
      n_impulses: 5
      floor_altitude_m: 150000.0
    state_timeout_s: 20.0
    midcourse_corrections: 1        # not in Algorithm 1: see the header
