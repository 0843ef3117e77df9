# Result code and message of a simulation_interfaces service call (ros-simulation/simulation_interfaces).
# Services add codes of their own above 100.

# The simulator does not support this feature (or these options of it).
uint8 FEATURE_UNSUPPORTED   = 0
uint8 OK                    = 1
# Nothing matched the input (e.g. no entity of that name).
uint8 NOT_FOUND             = 2
# The simulator is not in a state this call accepts (e.g. it needs to be paused and is not).
uint8 INCORRECT_STATE       = 3
# The feature is supported and the input valid, yet the request could not be carried out;
# error_message says why (a service's own, more specific codes come first).
uint8 OPERATION_FAILED      = 4

uint8 result                          # the code above to check on return
string error_message                  # what went wrong, when that helps
