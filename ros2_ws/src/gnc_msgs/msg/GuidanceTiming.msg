# Wall-clock cost of one guidance decision, on /guidance/timing. Not deterministic (it depends on
# the machine and its load), so it is kept apart from /guidance/status, whose content is.
# header.stamp: stamp of the state the decision started from (the same as its GuidanceStatus).

std_msgs/Header header

# Index of the horizon (impulse) decided, as in GuidanceStatus.
uint32 horizon
# What was decided: "design", "tracking", "final", "midcourse", "match", "hold", "reference".
string kind
# Wall-clock time spent on it [s].
float64 wall_time_s
