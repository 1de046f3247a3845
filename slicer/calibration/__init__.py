"""Resistance test coupons and the fit of the conductive filament's resistivity."""
