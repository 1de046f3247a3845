// A small mock of the Arduino API for compiling the tpsense core on the host.
// Time is simulated: every tick read advances the clock by mock_ticks_per_poll; the receive
// pin follows an RC charge with time constant mock_tau_ticks (negative: never crosses).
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
extern uint32_t mock_ticks_per_poll;
extern bool mock_stuck_high;        // the receive pin reads high whatever happens
extern uint64_t mock_now;           // simulated clock, ticks
extern int mock_interrupts_off;     // > 0 while interrupts are disabled

#endif
