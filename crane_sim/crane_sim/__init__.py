"""Simulated crane lab: the plant node and its ROS-free simulation cores."""
