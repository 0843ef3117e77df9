# Clock + orbit plant only: one orbit of the servicer and of the target of the NMPC paper's example
# (Section 5: i = 5 deg, Omega = 10 deg; servicer a = 7000 km, e = 0.05, theta_S(0) = 270 deg;
# target 7500 km circular, theta_T(0) = 0), coasting under point mass + J2 (Cowell, RK4 5 s).
# The figures compare every published state with an independent DOP853 propagation
# (orbit_plant.figures). 6,500 s of sim time in 10 s steps (651 ticks).
scenario:
  description: 'Orbit plant coast: servicer and target of the paper example, one orbit, vs DOP853'
  nodes:
    sim_clock: {package: gnc_sim, executable: sim_clock}
    orbit_plant: {package: orbit_plant, executable: orbit_plant}
  record: [/servicer/orbit_state, /target/orbit_state]
  figures: orbit_plant.figures:compute
  seed: 1

sim_clock:
  ros__parameters:
    mode: lockstep
    step_s: 10.0
    start_s: 0.0
    end_s: 6500.0
    ack_timeout_s: 10.0
    participants: [orbit_plant, recorder]

orbit_plant:
  ros__parameters:
    spacecraft: [servicer, target]
    truth_model: cowell             # or paper (mean secular + Appendix A periodic terms)
    constants: standard
    integration_step_s: 5.0         # RK4 sub-step [s]
    servicer:
      initial_state: paper_example
      disturbance_fraction_of_j2: 0.0
    target:
      initial_state: paper_example
      disturbance_fraction_of_j2: 0.0
