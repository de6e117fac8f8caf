"""Code generators of crane_description (development tools; need sympy)."""
