"""What a coupon print holds when the user asks for nothing else (planner and command line)."""

#: Lengths of the horizontal traces between their pads, mm.
DEFAULT_HORIZONTAL_MM: tuple[float, ...] = (40.0, 80.0, 120.0, 160.0)
#: Heights of the via columns between their pads, mm (rounded to whole layers).
DEFAULT_VERTICAL_MM: tuple[float, ...] = (10.0, 20.0, 30.0, 40.0)
#: Copies of each length.
DEFAULT_SAMPLES = 3
#: Copies of each serpentine coupon.
DEFAULT_SERPENTINE_SAMPLES = 2
