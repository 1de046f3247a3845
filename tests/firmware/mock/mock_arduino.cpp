// The mock Arduino API and the host build's platform functions (see Arduino.h).
#include "Arduino.h"

#include <math.h>

#include "tpsense_platform.h"

MockSerial Serial;
double mock_tau_ticks = 1000.0;
double mock_threshold_rise = 0.5;
double mock_threshold_fall = 0.5;
bool mock_stuck_high = false;
double mock_now = 0.0;
int mock_interrupts_off = 0;
// From avr-objdump of the R3 build: tp_ticks() with its call and return, one look at the
// capture flag and the loop's jump, tp_start_edge() with its edge selection and extension.
double mock_cost_ticks = 40.0;
double mock_cost_poll = 5.0;
double mock_cost_start = 70.0;
uint32_t mock_rising_starts[64];
unsigned mock_rising_count = 0;

static const double kUnitNs = 62.5;
static bool send_high = false;
static bool pin_high = false;
static double edge_at = 0.0;
static double level_at_edge = 0.0;  // object voltage / supply at the last send edge
static bool armed = false;
static double crossing_at = -1.0;   // when the armed edge crosses; < 0: never

static double level_at(double t) {
  if (mock_tau_ticks < 0) return 0.0;
  double target = send_high ? 1.0 : 0.0;
  return target + (level_at_edge - target) * exp(-(t - edge_at) / mock_tau_ticks);
}

static void drive(bool high, double at) {
  if (high == send_high) return;
  level_at_edge = level_at(at);
  edge_at = at;
  send_high = high;
}

void pinMode(uint8_t, uint8_t) {}
void digitalWrite(uint8_t, uint8_t value) { tp_send(value == HIGH); }
int digitalRead(uint8_t) { return tp_receive_high() ? HIGH : LOW; }
void delayMicroseconds(unsigned int us) { mock_now += us * 1000.0 / kUnitNs; }
unsigned long micros() { return (unsigned long)(mock_now * kUnitNs / 1000.0); }
void noInterrupts() { mock_interrupts_off++; }
void interrupts() { mock_interrupts_off--; }

static_assert(MOCK_CAPTURE_SYNC_TICKS - MOCK_START_READ_TICKS == TP_LATENCY_TICKS,
              "the mock's latency is the one the host build reports");

void tp_timer_begin() {
  mock_now = 0.0;
  send_high = pin_high = armed = false;
  edge_at = level_at_edge = 0.0;
  mock_rising_count = 0;
}

uint32_t tp_ticks() {
  mock_now += mock_cost_ticks;
  return (uint32_t)floor(mock_now);
}

float tp_unit_ns() { return (float)kUnitNs; }
void tp_pins_begin(uint8_t, uint8_t) {}

bool tp_receive_high() {
  double level = level_at(mock_now);
  if (!pin_high && level >= mock_threshold_rise) pin_high = true;
  if (pin_high && level <= mock_threshold_fall) pin_high = false;
  return mock_stuck_high || pin_high;
}

void tp_send(bool high) { drive(high, mock_now); }

uint32_t tp_start_edge(bool high) {
  double edge = floor(mock_now);
  tp_receive_high();  // the pin's state before the edge
  drive(high, edge);
  mock_now += mock_cost_start;
  armed = true;
  crossing_at = -1.0;
  if (mock_tau_ticks >= 0 && !mock_stuck_high) {
    double from = level_at_edge;
    if (high && !pin_high && from < mock_threshold_rise)
      crossing_at = edge + mock_tau_ticks * log((1.0 - from) / (1.0 - mock_threshold_rise));
    if (!high && pin_high && from > mock_threshold_fall)
      crossing_at = edge + mock_tau_ticks * log(from / mock_threshold_fall);
  }
  uint32_t start = (uint32_t)edge + MOCK_START_READ_TICKS;
  if (high) mock_rising_starts[mock_rising_count++ % 64] = start;
  return start;
}

bool tp_edge_captured(uint32_t *at) {
  mock_now += mock_cost_poll;
  if (!armed || crossing_at < 0) return false;
  double latched = floor(crossing_at) + MOCK_CAPTURE_SYNC_TICKS;
  if (mock_now < latched) return false;
  armed = false;
  tp_receive_high();
  *at = (uint32_t)latched;
  return true;
}
