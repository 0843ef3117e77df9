# Magnetic dipole commanded to the magnetorquers, held (zero-order hold) until the next command.
# header.stamp: stamp of the state this command answers. header.frame_id: "body".

std_msgs/Header header

# Commanded dipole, body axes [A m^2], after saturation.
geometry_msgs/Vector3 dipole_body_am2
# Per-axis saturation flags (x, y, z): true where the coil limit clipped the command.
bool[3] saturated
