"""Point classification: components (roof, facade, glazing, …) on every point."""
