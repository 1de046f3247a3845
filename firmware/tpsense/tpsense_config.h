// tpsense: every setting in one place. See ../PROTOCOL.md for what the board sends.
#ifndef TPSENSE_CONFIG_H
#define TPSENSE_CONFIG_H

// Wiring (see ../README.md): the send pin charges the object through the external resistor;
// the receive pin sits on the object's wiring point. On the Uno R3 the receive pin must be
// D8: it is ICP1, the pin whose edges Timer1 timestamps in hardware.
#define TP_SEND_PIN 4
#define TP_RECEIVE_PIN 8

// Charge cycles averaged into one reading (the host may change it with "N<n>").
#define TP_DEFAULT_CYCLES 16
#define TP_MAX_CYCLES 1024

// An edge that has not crossed the threshold after this long is a timeout.
#define TP_TIMEOUT_US 10000UL

// After an edge, wait this many times its duration, at least TP_MIN_SETTLE_US: about 7 time
// constants, so the object is charged (or discharged) to within 0.1 % before the next edge.
#define TP_SETTLE_FACTOR 10
#define TP_MIN_SETTLE_US 20

// Before each charge, wait a pseudo-random 0 to TP_DITHER_US - 1 µs more, so periodic
// interference (mains hum, the millis() interrupt, USB frames) is met at random phases and
// averages out instead of adding the same bias to every charge.
#define TP_DITHER_US 64

#define TP_BAUD 115200
#define TP_FIRMWARE_VERSION "2.0.0"
#define TP_PROTOCOL_VERSION 2
// Longest command line the board takes, with its terminating zero.
#define TP_LINE_MAX 96
// Longest line the board sends, newline included (PROTOCOL.md: the host's bound too).
#define TP_OUT_MAX 160

#endif
