"""The printer, material and board profiles shipped with tpslice (TOML read by tpslice.profiles)."""
