"""Code generators of crane_control (development tools, standard library only)."""
