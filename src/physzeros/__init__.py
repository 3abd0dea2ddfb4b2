"""physzeros: zeros of undamped flexible spring-mass systems (catalogue filled in as modules land)."""
