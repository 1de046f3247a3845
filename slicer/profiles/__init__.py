"""Printer and material profiles: TOML data files validated against a schema that lives in code."""

from tpslice.profiles.loader import Profile, load_profile, load_profile_file, profile_catalogue

__all__ = ["Profile", "load_profile", "load_profile_file", "profile_catalogue"]
