"""Tests of the profiles: loading, storing and overriding."""
