// tpsense: every setting in one place. See ../PROTOCOL.md for what the board sends.
#ifndef TPSENSE_CONFIG_H
#define TPSENSE_CONFIG_H

// Wiring (see ../README.md): the send pin charges the object through the external resistor;
// the receive pin sits on the object's wiring point.
#define TP_SEND_PIN 4
#define TP_RECEIVE_PIN 2

// Charge cycles averaged into one reading (the host may change it with "N<n>").
#define TP_DEFAULT_CYCLES 16
#define TP_MAX_CYCLES 1024

// A charge that has not crossed the threshold after this long is a timeout.
#define TP_TIMEOUT_US 10000UL

// After the receive pin reads low again, wait this many times the last charge time, at least
// TP_MIN_SETTLE_US: about 7 time constants, so the object is discharged to 0.1 %.
#define TP_SETTLE_FACTOR 10
#define TP_MIN_SETTLE_US 20

#define TP_BAUD 115200
#define TP_FIRMWARE_VERSION "1.0.0"
#define TP_PROTOCOL_VERSION 1
#define TP_LINE_MAX 96

#endif
