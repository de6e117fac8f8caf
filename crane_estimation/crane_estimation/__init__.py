"""Sensor driver and estimator of the crane lab (thesis ch. 5-6)."""
