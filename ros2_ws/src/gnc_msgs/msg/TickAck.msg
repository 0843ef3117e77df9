# Lockstep protocol: a participant tells the sim clock it has finished the tick stamped `stamp`.

# Sim time of the tick acknowledged (the /clock value received).
builtin_interfaces/Time stamp
# The participant's name as declared in the clock's `participants` parameter.
string participant
