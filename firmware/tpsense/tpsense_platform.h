// tpsense: the few things that differ between boards. Everything else is in tpsense_core.
//   tp_timer_begin()         start the tick counter
//   tp_ticks()               ticks since then (32-bit, wraps)
//   tp_unit_ns()             length of one tick, ns
//   tp_pins_begin(s, r)      set up the send (output) and receive (input) pins
//   tp_send(level)           drive the send pin (untimed)
//   tp_receive_high()        read the receive pin
//   tp_start_edge(level)     arm the timing of the receive pin's next edge towards level,
//                            drive the send pin to level; returns the tick it was driven at
//   tp_edge_captured(&at)    true once the armed edge happened; at: its tick
//   TP_BOARD                 board name reported in the info reply
//   TP_TIMING                how an edge is timed: "capture" (timer hardware) or "poll"
//   TP_LATENCY_TICKS         fixed ticks every timed edge reads longer than it is
#ifndef TPSENSE_PLATFORM_H
#define TPSENSE_PLATFORM_H

#include <Arduino.h>
#include <stdint.h>

#include "tpsense_config.h"

#if defined(ARDUINO_ARCH_AVR)
// Uno R3 (ATmega328P, 16 MHz): Timer1 without prescaler, one tick per clock. The receive pin
// is ICP1 (D8): Timer1 copies its count into ICR1 on the edge, whatever the CPU is doing, so
// an edge is timed to one tick with interrupts on. Overflows are counted by polling, which
// the waiting loops do continuously. Latency: the start count is read one cycle after the
// send pin changes and the capture is taken two cycles (the input synchroniser) after the
// crossing, so an edge reads about one tick long.
#if TP_RECEIVE_PIN != 8
#error "On the Uno R3 the receive pin must be 8 (ICP1): only that pin's edges are timestamped"
#endif
#define TP_BOARD "uno-r3"
#define TP_TIMING "capture"
#define TP_LATENCY_TICKS 1
void tp_timer_begin();
uint32_t tp_ticks();
inline float tp_unit_ns() { return 1e9f / F_CPU; }
extern volatile uint8_t *tp_send_register;
extern uint8_t tp_send_mask;
void tp_pins_begin(uint8_t send_pin, uint8_t receive_pin);
inline bool tp_receive_high() { return (PINB & _BV(PINB0)) != 0; }
void tp_send(bool high);
uint32_t tp_start_edge(bool high);
bool tp_edge_captured(uint32_t *at);

#elif defined(ARDUINO_ARCH_RENESAS)
// Uno R4 Minima and WiFi (RA4M1, Cortex-M4, 48 MHz): the core's cycle counter (DWT), and the
// edge found by polling the pin (not compiled in CI: see ../README.md).
#define TP_BOARD "uno-r4"
#define TP_TIMING "poll"
#define TP_LATENCY_TICKS 0
void tp_timer_begin();
inline uint32_t tp_ticks() { return DWT->CYCCNT; }
inline float tp_unit_ns() { return 1e9f / SystemCoreClock; }
void tp_pins_begin(uint8_t send_pin, uint8_t receive_pin);
bool tp_receive_high();
void tp_send(bool high);
uint32_t tp_start_edge(bool high);
bool tp_edge_captured(uint32_t *at);

#else
// Host builds (unit tests): the mock Arduino API provides these, timing edges as the Uno
// R3's input capture does.
#define TP_BOARD "host-mock"
#define TP_TIMING "capture"
#define TP_LATENCY_TICKS 1
void tp_timer_begin();
uint32_t tp_ticks();
float tp_unit_ns();
void tp_pins_begin(uint8_t send_pin, uint8_t receive_pin);
bool tp_receive_high();
void tp_send(bool high);
uint32_t tp_start_edge(bool high);
bool tp_edge_captured(uint32_t *at);
#endif

#endif
