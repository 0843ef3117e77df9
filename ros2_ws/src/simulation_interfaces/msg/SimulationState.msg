# The state of a simulation, as set by SetSimulationState and read by GetSimulationState.
# Names, types and values are those of ros-simulation/simulation_interfaces (see README.md);
# the comments here are this workspace's own summary of what the standard says.

# Stopped: paused and reset to the start; the usual state right after the simulator starts.
# From stopped the simulation can be played, or paused (started without any step taken yet).
uint8 STATE_STOPPED          = 0

# Playing: time advances; can be paused or stopped.
uint8 STATE_PLAYING          = 1

# Paused: time holds; can be played, or stopped (which resets it).
uint8 STATE_PAUSED           = 2

# Quitting: the simulator application is closing (stopping first if it was playing or paused);
# its simulation interfaces go away.
uint8 STATE_QUITTING         = 3

# No world is loaded: nothing can be played, paused or stopped.
uint8 STATE_NO_WORLD         = 4

# A world is being loaded: nothing can be played, paused or stopped until it is.
uint8 STATE_LOADING_WORLD    = 5

uint8 state
