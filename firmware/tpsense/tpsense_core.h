// tpsense: measuring, averaging, framing and commands (the same code on every board and in
// the host unit tests). The line format is ../PROTOCOL.md.
#ifndef TPSENSE_CORE_H
#define TPSENSE_CORE_H

#include <stddef.h>
#include <stdint.h>

#include "tpsense_config.h"

// tp_measure_once results.
#define TP_OK 0
#define TP_TIMEOUT (-1)
#define TP_STUCK_HIGH (-2)

struct TpState {
  uint16_t cycles;          // charge cycles per reading
  uint32_t timeout_ticks;   // an edge longer than this is a timeout
  uint32_t last_ticks;      // longer edge of the last charge, for the settle wait
  uint32_t sequence;        // number of the next line sent
  uint16_t dither;          // state of the start-phase dither's pseudo-random sequence
  char input[TP_LINE_MAX];
  uint8_t input_length;
  bool input_overflow;
};

extern TpState tp_state;

// Start the timer, set up the pins and the state, open the serial port.
void tp_setup();
// Answer any complete command line, then measure one reading and send it.
void tp_loop();

// One charge: discharge and settle, drive the send pin high and time the receive pin's
// rising edge, hold until charged, drive it low and time the falling edge. TP_OK with both
// times in ticks, TP_TIMEOUT when an edge did not come within limit_ticks, or TP_STUCK_HIGH
// when the receive pin would not go low before the charge.
int tp_measure_once(uint32_t limit_ticks, uint32_t *rise_ticks, uint32_t *fall_ticks);
// XOR of the characters (the NMEA checksum).
uint8_t tp_checksum(const char *text, size_t length);
// "$TP,<version>,<sequence>,<body>*HH\n" into out (capacity bytes); returns its length, or 0
// when it does not fit.
size_t tp_frame(char *out, size_t capacity, uint32_t sequence, const char *body);
// Frame body with the next sequence number and send it.
void tp_send_line(const char *body);
// Carry out one command line (without its newline).
void tp_command(const char *line);
// Feed one received byte; a newline completes a command.
void tp_receive_byte(char c);
// The info reply's body.
size_t tp_info_body(char *out, size_t capacity);

#endif
