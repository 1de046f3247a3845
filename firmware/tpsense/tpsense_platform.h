// tpsense: the few things that differ between boards. Everything else is in tpsense_core.
//   tp_timer_begin()    start the tick counter
//   tp_ticks()          ticks since then (32-bit, wraps)
//   tp_unit_ns()        length of one tick, ns
//   tp_pins_begin(s, r) set up the send (output) and receive (input) pins
//   tp_send(level)      drive the send pin
//   tp_receive_high()   read the receive pin, fast
//   TP_BOARD            board name reported in the info reply
#ifndef TPSENSE_PLATFORM_H
#define TPSENSE_PLATFORM_H

#include <Arduino.h>
#include <stdint.h>

#if defined(ARDUINO_ARCH_AVR)
// Uno R3 (ATmega328P, 16 MHz): Timer1 without prescaler, one tick per clock; overflows are
// counted by polling, which the measuring loop does continuously.
#define TP_BOARD "uno-r3"
void tp_timer_begin();
uint32_t tp_ticks();
inline float tp_unit_ns() { return 1e9f / F_CPU; }
extern volatile uint8_t *tp_receive_register;
extern uint8_t tp_receive_mask;
extern volatile uint8_t *tp_send_register;
extern uint8_t tp_send_mask;
void tp_pins_begin(uint8_t send_pin, uint8_t receive_pin);
inline bool tp_receive_high() { return (*tp_receive_register & tp_receive_mask) != 0; }
inline void tp_send(bool high) {
  if (high) *tp_send_register |= tp_send_mask; else *tp_send_register &= ~tp_send_mask;
}

#elif defined(ARDUINO_ARCH_RENESAS)
// Uno R4 Minima and WiFi (RA4M1, Cortex-M4, 48 MHz): the core's cycle counter (DWT).
#define TP_BOARD "uno-r4"
void tp_timer_begin();
inline uint32_t tp_ticks() { return DWT->CYCCNT; }
inline float tp_unit_ns() { return 1e9f / SystemCoreClock; }
void tp_pins_begin(uint8_t send_pin, uint8_t receive_pin);
bool tp_receive_high();
void tp_send(bool high);

#else
// Host builds (unit tests): the mock Arduino API provides these.
#define TP_BOARD "host-mock"
void tp_timer_begin();
uint32_t tp_ticks();
float tp_unit_ns();
void tp_pins_begin(uint8_t send_pin, uint8_t receive_pin);
bool tp_receive_high();
void tp_send(bool high);
#endif

#endif
