"""Simulation: the contact plant, the closed loop, run files, metrics."""
