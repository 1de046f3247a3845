// tpsense: board-specific pieces (see tpsense_platform.h).
#include "tpsense_platform.h"

#if defined(ARDUINO_ARCH_AVR)
volatile uint8_t *tp_send_register;
uint8_t tp_send_mask;
static uint16_t overflows;

void tp_timer_begin() {
  TCCR1A = 0;
  TCCR1B = _BV(CS10);  // clock / 1, no noise canceller, capture on the falling edge
  TIMSK1 = 0;          // no interrupt: overflows and captures are polled
  TCNT1 = 0;
  TIFR1 = _BV(TOV1) | _BV(ICF1);
  overflows = 0;
}

uint32_t tp_ticks() {
  uint16_t low = TCNT1;
  if (TIFR1 & _BV(TOV1)) {
    TIFR1 = _BV(TOV1);
    overflows++;
    low = TCNT1;
  }
  return ((uint32_t)overflows << 16) | low;
}

// The 32-bit tick of a 16-bit count latched at most 65535 ticks ago.
static uint32_t extend(uint16_t count) {
  uint32_t now = tp_ticks();
  return now - (uint16_t)((uint16_t)now - count);
}

void tp_pins_begin(uint8_t send_pin, uint8_t receive_pin) {
  pinMode(send_pin, OUTPUT);
  pinMode(receive_pin, INPUT);
  tp_send_register = portOutputRegister(digitalPinToPort(send_pin));
  tp_send_mask = digitalPinToBitMask(send_pin);
}

void tp_send(bool high) {
  uint8_t sreg = SREG;
  cli();
  if (high) *tp_send_register |= tp_send_mask; else *tp_send_register &= ~tp_send_mask;
  SREG = sreg;
}

uint32_t tp_start_edge(bool high) {
  if (high) TCCR1B |= _BV(ICES1); else TCCR1B &= ~_BV(ICES1);
  TIFR1 = _BV(ICF1);  // changing the edge may set the flag
  uint8_t keep = high ? 0xFF : (uint8_t)~tp_send_mask;
  uint8_t set = high ? tp_send_mask : 0;
  uint8_t sreg = SREG, scratch;
  uint16_t count;
  // The same instructions between the pin write and the count read every time, with
  // interrupts off only for these eleven cycles, so the start tick is a fixed distance from
  // the edge.
  asm volatile(
      "cli\n\t"
      "ld %[v], %a[port]\n\t"
      "and %[v], %[keep]\n\t"
      "or %[v], %[set]\n\t"
      "st %a[port], %[v]\n\t"
      "lds %A[count], %[low]\n\t"
      "lds %B[count], %[high]\n\t"
      "out __SREG__, %[sreg]\n\t"
      : [v] "=&r"(scratch), [count] "=&r"(count)
      : [port] "e"(tp_send_register), [keep] "r"(keep), [set] "r"(set),
        [low] "n"(_SFR_MEM_ADDR(TCNT1L)), [high] "n"(_SFR_MEM_ADDR(TCNT1H)), [sreg] "r"(sreg)
      : "memory");
  return extend(count);
}

bool tp_edge_captured(uint32_t *at) {
  if (!(TIFR1 & _BV(ICF1))) return false;
  *at = extend(ICR1);
  return true;
}

#elif defined(ARDUINO_ARCH_RENESAS)
static uint8_t send_pin_, receive_pin_;
static bool armed_high;

void tp_timer_begin() {
  CoreDebug->DEMCR |= CoreDebug_DEMCR_TRCENA_Msk;
  DWT->CYCCNT = 0;
  DWT->CTRL |= DWT_CTRL_CYCCNTENA_Msk;
}

void tp_pins_begin(uint8_t send_pin, uint8_t receive_pin) {
  send_pin_ = send_pin;
  receive_pin_ = receive_pin;
  pinMode(send_pin, OUTPUT);
  pinMode(receive_pin, INPUT);
}

bool tp_receive_high() { return digitalRead(receive_pin_) == HIGH; }
void tp_send(bool high) { digitalWrite(send_pin_, high ? HIGH : LOW); }

uint32_t tp_start_edge(bool high) {
  armed_high = high;
  tp_send(high);
  return DWT->CYCCNT;
}

bool tp_edge_captured(uint32_t *at) {
  if (tp_receive_high() != armed_high) return false;
  *at = DWT->CYCCNT;
  return true;
}
#endif
