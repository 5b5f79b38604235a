"""Equations, species data and FMI plumbing shared by every FMU (packed into each)."""
