"""Seed 001: T-S fuzzy model of the vehicle and fuzzy reliable (PDC) controllers."""
