# Phase of the mission, published by the mission manager (flight software) on every change, on
# /mission/phase (reliable, transient-local: a late subscriber gets the current phase at once).
# header.stamp: sim time at which this phase begins (the tick at which it was decided).
# header.frame_id: "" (no vector in this message).

std_msgs/Header header

uint8 DETUMBLE = 1     # magnetorquers damp the tumble; guidance does not fire
uint8 RENDEZVOUS = 2   # body rates under control: guidance designs the reference online and flies it
uint8 HOLD = 3         # arrived (velocity-matching impulse flown): guidance keeps the servicer near the target
uint8 FAILED = 4       # the mission cannot go on (e.g. no reference exists from this geometry): see reason

# One of the constants above.
uint8 phase
# Its name: "detumble", "rendezvous", "hold" or "failed".
string name
# Why the phase began, in words (the condition met and the numbers that met it).
string reason
# 0 for the first phase, then 1, 2, ... for each change.
uint32 sequence
# Norm of the body's absolute angular velocity at the change [rad/s] (NaN if unknown).
float64 body_rate_radps
