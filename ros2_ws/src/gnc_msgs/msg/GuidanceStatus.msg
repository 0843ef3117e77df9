# Diagnostics of the NMPC guidance node, one per decision (a horizon solved, the online design of
# the reference, a hold correction). Deterministic: the same run gives the same messages (the
# wall-clock cost of each decision is on /guidance/timing, gnc_msgs/GuidanceTiming).
# header.stamp: stamp of the state the decision started from. header.frame_id: "eci" (the frame of
# the states the predictions are made in).

std_msgs/Header header

# Index of the horizon being solved (1-based, as the paper's t_1..t_{N-1}).
uint32 horizon
# Optimal cost of the horizon's problem [dimensionless, paper's scaling].
float64 cost
# Predicted miss distance to the target at the end of the horizon [m].
float64 predicted_miss_m
# What was decided: "design" (the online reference design), "tracking" (29), "final" (31),
# "midcourse" (a re-solve of (31)), "match" (the velocity-matching impulse), "hold" (a hold
# correction after arrival), "reference" (a fallback to the reference impulse).
string kind
# Generations the genetic algorithm ran.
uint32 generations
# Process model used for prediction ("paper", "first_order", "cowell", ...).
string process_model
# True when the command published for this horizon is the reference impulse u_d instead of a
# solve (no state within the timeout, no feasible candidate, a failed solve); for kind "design":
# no reference could be designed (the mission fails, message says why).
bool fallback
# Why, when fallback is true (the error the node also logged); empty otherwise.
string message
