# State of the sim clock, published on every change of mode or pause and periodically.

# Sim time of the last tick published.
builtin_interfaces/Time stamp
# Ticks published so far.
uint64 ticks
# Sim time at which the run ends.
builtin_interfaces/Time end
# "lockstep", "paced" or "fast".
string mode
bool paused
# True once the last tick has been published and acknowledged.
bool finished
