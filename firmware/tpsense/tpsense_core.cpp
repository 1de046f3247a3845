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
  tp_state.dither = 0xACE1;
  tp_state.input_length = 0;
  tp_state.input_overflow = false;
  Serial.begin(TP_BAUD);
}

static void wait_us(uint32_t us) {
  // delayMicroseconds is exact only up to 16383 µs.
  for (; us > 10000; us -= 10000) delayMicroseconds(10000);
  delayMicroseconds((unsigned int)us);
}

static uint32_t settle_us(uint32_t edge_ticks) {
  uint32_t us = (uint32_t)(edge_ticks * TP_SETTLE_FACTOR * tp_unit_ns() / 1000);
  return us > TP_MIN_SETTLE_US ? us : TP_MIN_SETTLE_US;
}

static uint16_t next_dither_us() {
  uint16_t x = tp_state.dither;  // xorshift16
  x ^= x << 7;
  x ^= x >> 9;
  x ^= x << 8;
  tp_state.dither = x;
  return x % TP_DITHER_US;
}

static int time_edge(bool rising, uint32_t limit_ticks, uint32_t *ticks) {
  uint32_t start = tp_start_edge(rising), at;
  while (!tp_edge_captured(&at)) {
    if (tp_ticks() - start > limit_ticks) return TP_TIMEOUT;
  }
  *ticks = at - start;
  return TP_OK;
}

int tp_measure_once(uint32_t limit_ticks, uint32_t *rise_ticks, uint32_t *fall_ticks) {
  tp_send(false);
  uint32_t start = tp_ticks();
  while (tp_receive_high()) {
    if (tp_ticks() - start > limit_ticks) return TP_STUCK_HIGH;
  }
  wait_us(settle_us(tp_state.last_ticks) + next_dither_us());
  if (time_edge(true, limit_ticks, rise_ticks) != TP_OK) {
    tp_send(false);
    return TP_TIMEOUT;
  }
  wait_us(settle_us(*rise_ticks));  // charge fully, so the fall starts from the supply
  if (time_edge(false, limit_ticks, fall_ticks) != TP_OK) return TP_TIMEOUT;
  tp_state.last_ticks = *rise_ticks > *fall_ticks ? *rise_ticks : *fall_ticks;
  return TP_OK;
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
  char line[TP_OUT_MAX + 1];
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
                   "timeout_us=%lu,timing=%s,edges=both,latency_ticks=%d", TP_BOARD,
                   TP_FIRMWARE_VERSION, unit, (unsigned)tp_state.cycles, TP_SEND_PIN,
                   TP_RECEIVE_PIN, (unsigned long)TP_TIMEOUT_US, TP_TIMING, TP_LATENCY_TICKS);
  return n < 0 ? 0 : (size_t)n;
}

void tp_command(const char *line) {
  char body[TP_OUT_MAX];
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
  unsigned long board_us = micros();
  uint32_t rise_total = 0, fall_total = 0, rise, fall;
  char body[48];
  for (uint16_t i = 0; i < tp_state.cycles; i++) {
    int result = tp_measure_once(tp_state.timeout_ticks, &rise, &fall);
    if (result == TP_TIMEOUT) {
      snprintf(body, sizeof body, "T,%lu,%lu", board_us, (unsigned long)tp_state.timeout_ticks);
      tp_send_line(body);
      return;
    }
    if (result == TP_STUCK_HIGH) {
      tp_send_line("E,STUCK_HIGH");
      return;
    }
    rise_total += rise;
    fall_total += fall;
  }
  snprintf(body, sizeof body, "R,%lu,%lu,%lu,%u", board_us, (unsigned long)rise_total,
           (unsigned long)fall_total, (unsigned)tp_state.cycles);
  tp_send_line(body);
}
