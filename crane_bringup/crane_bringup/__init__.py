"""Bringup of the crane lab: launch, configuration, test harness and the crane command."""
