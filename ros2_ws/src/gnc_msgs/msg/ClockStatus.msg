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
# Lockstep, once a timeout ended the run: the participants named as late (those of waiting_for
# that were not parked waiting for an input of this tick, i.e. for the late ones' data; all of
# waiting_for when every one of them was parked). Empty otherwise.
string[] late
# Empty while healthy; otherwise why the clock stopped (e.g. an acknowledgement timeout).
string error
