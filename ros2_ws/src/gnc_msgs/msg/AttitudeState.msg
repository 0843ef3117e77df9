# Rigid-body attitude state, published by the attitude plant each tick.
# header.stamp: sim time of the state. header.frame_id: "body".

std_msgs/Header header

# Attitude of the body frame relative to the orbit (LVLH) frame, as a unit quaternion that
# rotates orbit-frame vectors into body-frame vectors (geometry_msgs order: x, y, z vector part, w scalar).
geometry_msgs/Quaternion q_orbit_to_body
# Absolute (inertial) angular velocity of the body, in body axes [rad/s].
geometry_msgs/Vector3 angular_velocity_body_radps
# Geomagnetic field at the spacecraft, in body axes [T].
geometry_msgs/Vector3 magnetic_field_body_t
