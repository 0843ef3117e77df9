# An impulse commanded by guidance, flown by the plant as a finite burn of constant acceleration.
# header.stamp: stamp of the state this command answers. header.frame_id: "eci".

std_msgs/Header header

# Spacecraft that fires ("servicer").
string spacecraft
# Sim time at which the burn starts.
builtin_interfaces/Time burn_start
# Burn duration [s]; the plant applies delta_v / burn_duration_s as constant acceleration.
float64 burn_duration_s
# Velocity change in ECI [m/s].
geometry_msgs/Vector3 delta_v_eci_mps
