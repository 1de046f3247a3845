"""``tpslice pick``: a local web page to place touchpoints and wiring points on a model."""
