"""Reading a printed touch object: the tpsense serial protocol, ports, calibration, live
recognition, SNR, and a simulated device (``sim://``)."""
