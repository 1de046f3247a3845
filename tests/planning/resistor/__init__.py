"""Tests of the resistor planner."""
