# Diagnostics of the NMPC guidance node, one per solved horizon.
# header.stamp: stamp of the state the solve started from.

std_msgs/Header header

# Index of the horizon being solved (1-based, as the paper's t_1..t_{N-1}).
uint32 horizon
# Optimal cost of the horizon's problem [dimensionless, paper's scaling].
float64 cost
# Predicted miss distance to the target at the end of the horizon [m].
float64 predicted_miss_m
# Wall-clock time spent solving [s].
float64 solve_wall_time_s
# Generations the genetic algorithm ran.
uint32 generations
# Process model used for prediction ("paper", "first_order", "cowell", ...).
string process_model
# True when the command published for this horizon is the reference impulse u_d instead of a
# solve (no state within the timeout, no feasible candidate, a failed solve).
bool fallback
# Why, when fallback is true (the error the node also logged); empty otherwise.
string message
