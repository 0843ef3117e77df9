# The default scenario (`./gnc run`): the sim clock in lockstep with a 1-DOF spinning rigid body
# (demo_plant) and a magnetorquer rate-damping law (demo_controller). 60 s of sim time in 0.1 s
# steps (601 ticks); runs in a few seconds. Later issues replace it with the real mission.
# A ROS 2 params file (node name -> ros__parameters) plus the reserved key `scenario`
# (docs/scenarios.md).
scenario:
  description: 'Demo graph: sim clock, a spinning plant and a rate-damping controller'
  nodes:
    sim_clock: {package: gnc_sim, executable: sim_clock}
    plant: {package: gnc_sim, executable: demo_plant}
    controller: {package: gnc_sim, executable: demo_controller}
  record: [/demo/attitude_state, /demo/dipole_command]
  figures: gnc_sim.demo.figures:compute
  seed: 1

sim_clock:
  ros__parameters:
    mode: lockstep
    step_s: 0.1
    start_s: 0.0
    end_s: 60.0
    ack_timeout_s: 10.0
    participants: [plant, controller, recorder]

plant:
  ros__parameters:
    inertia_kgm2: 0.002             # about the spin (z) axis [kg m^2]
    initial_rate_radps: 0.3         # [rad/s]
    field_body_t: [2.0e-5, 1.0e-5, -3.0e-5]   # constant field in body axes [T]
    disturbance_torque_std_nm: 1.0e-7         # [N m], per step, seeded

controller:
  ros__parameters:
    gain: 1.0e-4                    # rate-damping gain [N m s]
    dipole_limit_am2: 0.5           # per-axis coil saturation [A m^2]
