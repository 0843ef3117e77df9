"""The sim clock: ``core`` (ROS-free tick arithmetic, acknowledgements, pacing) and ``node``."""
