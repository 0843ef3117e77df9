"""Functional core of the GNC simulation: plain numpy, no rclpy, vectorised over batches.

Subpackages: ``orbit`` (element conversions, J2 mean and periodic theory, Gauss matrix, Cowell
propagation), ``attitude`` (rigid-body dynamics, quaternion kinematics, geomagnetic field
models), ``detumble`` (magnetorquer control laws, saturation, detumbling metrics).
SI units throughout; every vector argument names its frame.
"""
