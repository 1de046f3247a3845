// A small mock of the Arduino API for compiling the tpsense core on the host.
// Time is simulated and continuous (in 62.5 ns ticks): every platform call advances the clock
// by what it costs on the Uno R3 (mock_cost_*), so a polling loop would show its step; the
// object follows an RC charge with time constant mock_tau_ticks (negative: never crosses);
// the receive pin switches at mock_threshold_rise going up and mock_threshold_fall going
// down (fractions of the supply); timed edges are latched as the R3's input capture does.
#ifndef MOCK_ARDUINO_H
#define MOCK_ARDUINO_H

#include <stddef.h>
#include <stdint.h>

#include <string>

#define HIGH 1
#define LOW 0
#define INPUT 0
#define OUTPUT 1

void pinMode(uint8_t pin, uint8_t mode);
void digitalWrite(uint8_t pin, uint8_t value);
int digitalRead(uint8_t pin);
void delayMicroseconds(unsigned int us);
unsigned long micros();
void noInterrupts();
void interrupts();

class MockSerial {
 public:
  void begin(unsigned long baud) { baud_ = baud; }
  int available() { return (int)(input_.size() - read_); }
  int read() { return read_ < input_.size() ? (unsigned char)input_[read_++] : -1; }
  size_t write(const uint8_t *data, size_t length) {
    output_.append((const char *)data, length);
    return length;
  }
  // Test side.
  void feed(const std::string &text) { input_ += text; }
  std::string take() { std::string out = output_; output_.clear(); return out; }
  unsigned long baud() const { return baud_; }

 private:
  std::string input_, output_;
  size_t read_ = 0;
  unsigned long baud_ = 0;
};

extern MockSerial Serial;

// Simulation controls.
extern double mock_tau_ticks;       // RC time constant in ticks; < 0: the pin never rises
extern double mock_threshold_rise;  // receive pin goes high at this level (fraction of 5 V)
extern double mock_threshold_fall;  // and low again at this one
extern bool mock_stuck_high;        // the receive pin reads high whatever happens
extern double mock_now;             // simulated clock, ticks
extern int mock_interrupts_off;     // > 0 while interrupts are disabled
// Cost of each platform call, ticks (cycles at 16 MHz, counted on the R3 build).
extern double mock_cost_ticks;      // tp_ticks()
extern double mock_cost_poll;       // tp_edge_captured() before the edge
extern double mock_cost_start;      // tp_start_edge()
// Ticks from the send pin's change to the start count's read, and from the crossing to the
// capture (the input synchroniser): together TP_LATENCY_TICKS.
#define MOCK_START_READ_TICKS 1
#define MOCK_CAPTURE_SYNC_TICKS 2
extern uint32_t mock_rising_starts[64];  // start ticks of the last timed rising edges
extern unsigned mock_rising_count;

#endif
