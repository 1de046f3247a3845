"""One module per ``tpslice`` command: its parser next to its handler."""
