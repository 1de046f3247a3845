"""Tests of the body planner."""
