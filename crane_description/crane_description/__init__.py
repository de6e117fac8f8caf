"""Physical model of the knuckleboom crane lab (thesis ch. 3)."""
