"""G-code: the only package that knows G-code text (writing it and reading it back)."""
