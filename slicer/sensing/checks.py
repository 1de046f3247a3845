"""Whether a calibration can be trusted: its classes stand apart from the baseline and in the
order the design predicts (after `calibrate`), and it was made on this board and design
(before `run`). Each check returns sentences for the user; none means all is well."""

from __future__ import annotations

import numpy as np

from tpslice.sensing.calibrate import Calibration, Design
from tpslice.sensing.protocol import Info
from tpslice.sensing.snr import USABLE

#: Board info fields that must match between the calibration and the board: the same kind
#: of board with the same timing (the USB serial number is compared when both have one).
SAME_BOARD_FIELDS = ("board", "unit_ns", "timing", "edges", "send", "receive")


def calibration_warnings(calibration: Calibration) -> list[str]:
    """What is wrong with a calibration just made: touchpoints that do not stand out from
    the baseline (SNR below `USABLE`), or that are not ordered like the design's predicted
    delays."""
    warnings = []
    base = calibration.baseline
    for point in calibration.touchpoints:
        snr = abs(point.mean_us - base.mean_us) / point.std_us
        if snr < USABLE:
            warnings.append(
                f"touchpoint {point.name!r} reads {point.mean_us:.3f} µs ± {point.std_us:.3f}, "
                f"not apart from no touch ({base.mean_us:.3f} µs; SNR {snr:.1f} < "
                f"{USABLE:g}): was it touched, and is the wire on it?")
    design = calibration.design
    if design is not None and len(design.predicted_delay_us) == len(calibration.touchpoints):
        measured = np.argsort([p.mean_us for p in calibration.touchpoints], kind="stable")
        predicted = np.argsort(design.predicted_delay_us, kind="stable")
        if not np.array_equal(measured, predicted):
            names = [calibration.touchpoints[i].name for i in measured]
            expected = [calibration.touchpoints[i].name for i in predicted]
            warnings.append(f"the touchpoints read in the order {', '.join(names)} but "
                            f"{design.report} predicts {', '.join(expected)}: a point touched "
                            "out of turn, or another design's report")
    return warnings


def foreign_warnings(calibration: Calibration, info: Info, usb_serial: str | None,
                     design: Design | None) -> list[str]:
    """Why a calibration may belong to another board or design than the one in use."""
    warnings = []
    for key in SAME_BOARD_FIELDS:
        made, now = calibration.board.get(key), info.fields.get(key)
        if made != now:
            warnings.append(f"the calibration was made on a board with {key}={made}, this "
                            f"one has {key}={now}; calibrate again on this board")
            break
    made_serial = calibration.board.get("usb_serial")
    if not warnings and made_serial and usb_serial and made_serial != usb_serial:
        warnings.append(f"the calibration was made on the board with USB serial {made_serial}, "
                        f"this one is {usb_serial}; calibrate again on this board")
    if design is not None:
        if calibration.design is None:
            warnings.append("the calibration does not say which design it was made for; "
                            f"calibrate again with --report {design.report}")
        elif calibration.design.sha256 != design.sha256:
            warnings.append(f"the calibration was made for {calibration.design.report} "
                            f"(another design than {design.report}); calibrate again with "
                            f"--report {design.report}")
    return warnings
