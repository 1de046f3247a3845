"""The profiles a run uses when the user names none."""

#: The printer every command targets unless ``--printer`` names another.
DEFAULT_PRINTER = "snapmaker-j1s"
#: The body (T0) material unless ``--body-material`` names another.
DEFAULT_BODY_MATERIAL = "pla"
#: The conductive trace (T1) material unless ``--trace-material`` or ``--material`` names another.
DEFAULT_TRACE_MATERIAL = "protopasta-cdp"
#: The sensing board unless ``--board`` names another.
DEFAULT_BOARD = "arduino-uno-r4"
