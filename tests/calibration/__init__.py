"""Tests of the resistance coupons and the resistivity fit."""
