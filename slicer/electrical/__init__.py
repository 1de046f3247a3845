"""Electrical design: the RC-delay model of a touched object and the choice of resistances."""
