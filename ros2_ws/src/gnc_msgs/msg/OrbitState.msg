# Osculating Cartesian state of one spacecraft, published by the orbit plant each tick.
# header.stamp: sim time of the state. header.frame_id: "eci" (Earth-centred inertial, J2000 axes).

std_msgs/Header header

# Which spacecraft this is ("servicer", "target", ...).
string spacecraft

# Position of the centre of mass in ECI [m].
geometry_msgs/Vector3 position_eci_m
# Velocity of the centre of mass in ECI [m/s].
geometry_msgs/Vector3 velocity_eci_mps
# Mass [kg]; 0 when the plant does not model it.
float64 mass_kg
