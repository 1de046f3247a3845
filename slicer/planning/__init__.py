"""Planning: turn geometry into layers of tagged toolpaths (no G-code text here)."""
