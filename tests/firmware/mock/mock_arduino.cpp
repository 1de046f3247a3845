// The mock Arduino API and the host build's platform functions (see Arduino.h).
#include "Arduino.h"

#include <math.h>

#include "tpsense_platform.h"

MockSerial Serial;
double mock_tau_ticks = 1000.0;
uint32_t mock_ticks_per_poll = 4;
bool mock_stuck_high = false;
uint64_t mock_now = 0;
int mock_interrupts_off = 0;

static const double kUnitNs = 62.5;
static bool send_high = false;
static uint64_t edge_at = 0;
static double level_at_edge = 0.0;  // object voltage / supply at the last send edge

static double level() {
  if (mock_tau_ticks < 0) return send_high ? 0.0 : 0.0;
  double t = (double)(mock_now - edge_at);
  double target = send_high ? 1.0 : 0.0;
  return target + (level_at_edge - target) * exp(-t / mock_tau_ticks);
}

void pinMode(uint8_t, uint8_t) {}
void digitalWrite(uint8_t, uint8_t value) { tp_send(value == HIGH); }
int digitalRead(uint8_t) { return tp_receive_high() ? HIGH : LOW; }
void delayMicroseconds(unsigned int us) { mock_now += (uint64_t)(us * 1000.0 / kUnitNs); }
unsigned long micros() { return (unsigned long)(mock_now * kUnitNs / 1000.0); }
void noInterrupts() { mock_interrupts_off++; }
void interrupts() { mock_interrupts_off--; }

void tp_timer_begin() { mock_now = 0; }
uint32_t tp_ticks() {
  mock_now += mock_ticks_per_poll;
  return (uint32_t)mock_now;
}
float tp_unit_ns() { return (float)kUnitNs; }
void tp_pins_begin(uint8_t, uint8_t) {}
bool tp_receive_high() { return mock_stuck_high || level() >= 0.5; }
void tp_send(bool high) {
  if (high == send_high) return;
  level_at_edge = level();
  edge_at = mock_now;
  send_high = high;
}
