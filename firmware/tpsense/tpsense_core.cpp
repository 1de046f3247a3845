// tpsense: measuring, averaging, framing and commands (see tpsense_core.h).
#include "tpsense_core.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tpsense_config.h"
#include "tpsense_platform.h"

TpState tp_state;

static uint32_t us_to_ticks(uint32_t us) {
  return (uint32_t)((float)us * 1000.0f / tp_unit_ns());
}

void tp_setup() {
  tp_timer_begin();
  tp_pins_begin(TP_SEND_PIN, TP_RECEIVE_PIN);
  tp_send(false);
  tp_state.cycles = TP_DEFAULT_CYCLES;
  tp_state.timeout_ticks = us_to_ticks(TP_TIMEOUT_US);
  tp_state.last_ticks = 0;
  tp_state.sequence = 0;
  tp_state.input_length = 0;
  tp_state.input_overflow = false;
  Serial.begin(TP_BAUD);
}

int32_t tp_measure_once(uint32_t limit_ticks) {
  tp_send(false);
  uint32_t start = tp_ticks();
  while (tp_receive_high()) {
    if (tp_ticks() - start > limit_ticks) return TP_STUCK_HIGH;
  }
  uint32_t settle_us = (uint32_t)(tp_state.last_ticks * TP_SETTLE_FACTOR * tp_unit_ns() / 1000);
  delayMicroseconds(settle_us > TP_MIN_SETTLE_US ? settle_us : TP_MIN_SETTLE_US);
  noInterrupts();  // no timer interrupt between the edge and the count
  start = tp_ticks();
  tp_send(true);
  while (!tp_receive_high()) {
    if (tp_ticks() - start > limit_ticks) {
      interrupts();
      tp_send(false);
      return TP_TIMEOUT;
    }
  }
  uint32_t ticks = tp_ticks() - start;
  interrupts();
  tp_send(false);
  tp_state.last_ticks = ticks;
  return (int32_t)ticks;
}

uint8_t tp_checksum(const char *text, size_t length) {
  uint8_t sum = 0;
  for (size_t i = 0; i < length; i++) sum ^= (uint8_t)text[i];
  return sum;
}

size_t tp_frame(char *out, size_t capacity, uint32_t sequence, const char *body) {
  int head = snprintf(out, capacity, "$TP,%d,%lu,%s", TP_PROTOCOL_VERSION,
                      (unsigned long)sequence, body);
  if (head < 0 || (size_t)head + 5 > capacity) return 0;
  uint8_t sum = tp_checksum(out + 1, (size_t)head - 1);
  snprintf(out + head, capacity - head, "*%02X\n", sum);
  return (size_t)head + 4;
}

void tp_send_line(const char *body) {
  char line[TP_LINE_MAX + 8];
  size_t length = tp_frame(line, sizeof line, tp_state.sequence, body);
  if (length == 0) length = tp_frame(line, sizeof line, tp_state.sequence, "E,LINE_TOO_LONG");
  Serial.write((const uint8_t *)line, length);
  tp_state.sequence++;
}

static void format_ns(char *out, size_t capacity, float ns) {
  // snprintf on AVR has no %f: whole and thousandths by hand.
  uint32_t milli = (uint32_t)(ns * 1000.0f + 0.5f);
  snprintf(out, capacity, "%lu.%03lu", (unsigned long)(milli / 1000),
           (unsigned long)(milli % 1000));
}

size_t tp_info_body(char *out, size_t capacity) {
  char unit[16];
  format_ns(unit, sizeof unit, tp_unit_ns());
  int n = snprintf(out, capacity, "I,board=%s,fw=%s,unit_ns=%s,cycles=%u,send=%d,receive=%d,"
                   "timeout_us=%lu", TP_BOARD, TP_FIRMWARE_VERSION, unit,
                   (unsigned)tp_state.cycles, TP_SEND_PIN, TP_RECEIVE_PIN,
                   (unsigned long)TP_TIMEOUT_US);
  return n < 0 ? 0 : (size_t)n;
}

void tp_command(const char *line) {
  char body[TP_LINE_MAX];
  if (strcmp(line, "?") == 0) {
    tp_info_body(body, sizeof body);
    tp_send_line(body);
  } else if (line[0] == 'N') {
    char *end;
    long cycles = strtol(line + 1, &end, 10);
    if (*end != '\0' || end == line + 1 || cycles < 1 || cycles > TP_MAX_CYCLES) {
      tp_send_line("E,BAD_CYCLES");
      return;
    }
    tp_state.cycles = (uint16_t)cycles;
    tp_info_body(body, sizeof body);
    tp_send_line(body);
  } else if (line[0] != '\0') {
    tp_send_line("E,BAD_COMMAND");
  }
}

void tp_receive_byte(char c) {
  if (c == '\r') return;
  if (c == '\n') {
    if (tp_state.input_overflow) {
      tp_send_line("E,LINE_TOO_LONG");
    } else {
      tp_state.input[tp_state.input_length] = '\0';
      tp_command(tp_state.input);
    }
    tp_state.input_length = 0;
    tp_state.input_overflow = false;
    return;
  }
  if ((size_t)tp_state.input_length + 1 >= sizeof tp_state.input) {
    tp_state.input_overflow = true;
    return;
  }
  tp_state.input[tp_state.input_length++] = c;
}

void tp_loop() {
  while (Serial.available() > 0) tp_receive_byte((char)Serial.read());
  uint32_t total = 0;
  char body[32];
  for (uint16_t i = 0; i < tp_state.cycles; i++) {
    int32_t ticks = tp_measure_once(tp_state.timeout_ticks);
    if (ticks == TP_TIMEOUT) {
      snprintf(body, sizeof body, "T,%lu", (unsigned long)tp_state.timeout_ticks);
      tp_send_line(body);
      return;
    }
    if (ticks == TP_STUCK_HIGH) {
      tp_send_line("E,STUCK_HIGH");
      return;
    }
    total += (uint32_t)ticks;
  }
  snprintf(body, sizeof body, "R,%lu,%u", (unsigned long)total, (unsigned)tp_state.cycles);
  tp_send_line(body);
}
