# Lockstep protocol: a participant tells the sim clock it has finished the tick stamped `stamp`.

# Sim time of the tick acknowledged (the /clock value received).
builtin_interfaces/Time stamp
# The participant's name as declared in the clock's `participants` parameter.
string participant
# Sim time of the next tick the clock must wait for this participant (from its
# `lockstep_period_s` P: the next multiple of P after `stamp`); the clock does not wait for it at
# the ticks before. Zero (the default), or any time <= `stamp`: the next tick, whatever its time
# (a participant due at every tick). Must be a tick of the clock (start_s + k * step_s): otherwise
# the clock stops with an error naming the participant and `lockstep_period_s` (exit code 2).
builtin_interfaces/Time next_due
