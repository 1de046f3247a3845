"""The conductive deposit as a resistor network: beads, their contacts, the corner rule, the solve.

Shared by the planner (which cuts traces to length with it) and by ``verify`` (which reads it
back from G-code).
"""
