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
# Lockstep: participants that have not yet acknowledged the last tick.
string[] waiting_for
# Empty while healthy; otherwise why the clock stopped (e.g. an acknowledgement timeout).
string error
