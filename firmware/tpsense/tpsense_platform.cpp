// tpsense: board-specific pieces (see tpsense_platform.h).
#include "tpsense_platform.h"

#if defined(ARDUINO_ARCH_AVR)
volatile uint8_t *tp_receive_register;
uint8_t tp_receive_mask;
volatile uint8_t *tp_send_register;
uint8_t tp_send_mask;
static uint16_t overflows;

void tp_timer_begin() {
  TCCR1A = 0;
  TCCR1B = _BV(CS10);  // clock / 1
  TIMSK1 = 0;          // no interrupt: overflows are polled
  TCNT1 = 0;
  TIFR1 = _BV(TOV1);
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

void tp_pins_begin(uint8_t send_pin, uint8_t receive_pin) {
  pinMode(send_pin, OUTPUT);
  pinMode(receive_pin, INPUT);
  tp_receive_register = portInputRegister(digitalPinToPort(receive_pin));
  tp_receive_mask = digitalPinToBitMask(receive_pin);
  tp_send_register = portOutputRegister(digitalPinToPort(send_pin));
  tp_send_mask = digitalPinToBitMask(send_pin);
}

#elif defined(ARDUINO_ARCH_RENESAS)
static uint8_t send_pin_, receive_pin_;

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
#endif
