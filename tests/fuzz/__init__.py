"""Property-based fuzzing of every parser a user feeds."""
