"""Winch control of the crane lab: manual speed mode and soft landing (thesis §4.2)."""
