"""The mission: phase manager node (flight software) and the mission figures."""
