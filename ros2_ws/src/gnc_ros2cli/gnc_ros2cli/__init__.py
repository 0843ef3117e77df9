"""A subset of the ros2 command line for machines without ros2cli."""
