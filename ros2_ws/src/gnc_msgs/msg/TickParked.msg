# Lockstep protocol: a participant tells the sim clock it has received the tick stamped `stamp`
# and parked it: it waits for an input (a state, a command) before it can finish and acknowledge
# it. The clock uses it only to name the right culprit when a tick times out: a participant
# parked on an input of the current tick waits for another participant's work and is not the
# late one (docs/clock-protocol.md, "Who is late").

# Sim time of the tick parked (the /clock value received).
builtin_interfaces/Time stamp
# The participant's name as declared in the clock's `participants` parameter.
string participant
# Stamp of the input it waits for: `stamp` (an input of this tick, e.g. the plant's state for a
# controller) or an earlier tick's (e.g. a plant waiting for the command of the previous tick).
builtin_interfaces/Time input_stamp
# Topics of the input(s) it waits for (resolved names); empty: not said. The clock excuses a
# parked participant only while a participant publishing one of them is itself overdue: one whose
# input was published (its producers finished the tick) is late itself, e.g. stopped after parking.
string[] input_topics
