// Host unit tests of the tpsense core against the mock Arduino API.
// Run with no argument: every check, exit status 1 on a failure. With "frames": print the
// lines a short session produces (for the Python parser to read back).
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <string>

#include "Arduino.h"
#include "tpsense_core.h"

static int failures = 0;

#define CHECK(condition, ...)                              \
  do {                                                     \
    if (!(condition)) {                                    \
      failures++;                                          \
      printf("FAIL %s:%d: %s: ", __FILE__, __LINE__, #condition); \
      printf(__VA_ARGS__);                                 \
      printf("\n");                                        \
    }                                                      \
  } while (0)

static void reset(double tau) {
  mock_tau_ticks = tau;
  mock_stuck_high = false;
  mock_ticks_per_poll = 4;
  tp_setup();
  Serial.take();
}

static std::string expected_frame(unsigned long sequence, const char *body) {
  char head[128];
  snprintf(head, sizeof head, "TP,1,%lu,%s", sequence, body);
  unsigned sum = 0;
  for (const char *c = head; *c; c++) sum ^= (unsigned char)*c;
  char out[160];
  snprintf(out, sizeof out, "$%s*%02X\n", head, sum);
  return out;
}

static void test_framing() {
  char line[64];
  size_t n = tp_frame(line, sizeof line, 7, "R,100,4");
  CHECK(std::string(line) == expected_frame(7, "R,100,4"), "got %s", line);
  CHECK(n == strlen(line), "length %zu", n);
  char tiny[10];
  CHECK(tp_frame(tiny, sizeof tiny, 7, "R,100,4") == 0, "a frame that does not fit");
}

static void test_one_charge_takes_tau_ln2() {
  reset(1000.0);
  int32_t ticks = tp_measure_once(100000);
  CHECK(fabs(ticks - 1000.0 * log(2.0)) <= 2.0 * mock_ticks_per_poll, "ticks %ld",
        (long)ticks);
  CHECK(mock_interrupts_off == 0, "interrupts left off");
}

static void test_timeout_and_stuck_pin() {
  reset(-1.0);
  CHECK(tp_measure_once(5000) == TP_TIMEOUT, "no crossing is a timeout");
  CHECK(mock_interrupts_off == 0, "interrupts left off after a timeout");
  reset(1000.0);
  mock_stuck_high = true;
  CHECK(tp_measure_once(5000) == TP_STUCK_HIGH, "a pin that stays high");
}

static void test_readings_are_framed_averages() {
  reset(2000.0);
  tp_loop();
  tp_loop();
  std::string out = Serial.take();
  unsigned long seq, total, cycles;
  unsigned sum;
  int n = sscanf(out.c_str(), "$TP,1,%lu,R,%lu,%lu*%2X\n", &seq, &total, &cycles, &sum);
  CHECK(n == 4 && seq == 0 && cycles == TP_DEFAULT_CYCLES, "first line %s", out.c_str());
  double mean = (double)total / cycles;
  CHECK(fabs(mean - 2000.0 * log(2.0)) <= 2.0 * mock_ticks_per_poll, "mean %f", mean);
  size_t second = out.find('\n') + 1;
  CHECK(out.compare(second, 8, "$TP,1,1,") == 0, "second line %s", out.c_str() + second);
  char body[32];
  snprintf(body, sizeof body, "R,%lu,%lu", total, cycles);
  CHECK(out.substr(0, second) == expected_frame(0, body), "checksum of %s", out.c_str());
}

static void test_timeouts_and_errors_have_their_own_codes() {
  reset(-1.0);
  tp_loop();
  std::string out = Serial.take();
  CHECK(out.rfind("$TP,1,0,T,", 0) == 0, "timeout line %s", out.c_str());
  reset(1000.0);
  mock_stuck_high = true;
  tp_loop();
  out = Serial.take();
  CHECK(out == expected_frame(0, "E,STUCK_HIGH"), "error line %s", out.c_str());
}

static void test_commands() {
  reset(1000.0);
  Serial.feed("?\n");
  tp_loop();
  std::string out = Serial.take();
  CHECK(out.rfind(expected_frame(0, "I,board=host-mock,fw=" TP_FIRMWARE_VERSION
                                    ",unit_ns=62.500,cycles=16,send=4,receive=2,"
                                    "timeout_us=10000"), 0) == 0,
        "info reply %s", out.c_str());
  Serial.feed("N4\r\n");
  tp_loop();
  out = Serial.take();
  CHECK(out.find("cycles=4,") != std::string::npos, "after N4: %s", out.c_str());
  CHECK(out.find(",R,") != std::string::npos && out.find(",4*") != std::string::npos,
        "a reading of 4 cycles: %s", out.c_str());
  Serial.feed("N0\nX\n");
  tp_loop();
  out = Serial.take();
  CHECK(out.find(",E,BAD_CYCLES*") != std::string::npos, "N0: %s", out.c_str());
  CHECK(out.find(",E,BAD_COMMAND*") != std::string::npos, "X: %s", out.c_str());
  Serial.feed(std::string(200, 'x') + "\n?\n");
  tp_loop();
  out = Serial.take();
  CHECK(out.find(",E,LINE_TOO_LONG*") != std::string::npos, "long line: %s", out.c_str());
  CHECK(out.find(",I,board=") != std::string::npos, "the next command still works: %s",
        out.c_str());
  CHECK(Serial.baud() == 115200, "baud %lu", Serial.baud());
}

int main(int argc, char **argv) {
  if (argc > 1 && strcmp(argv[1], "frames") == 0) {
    reset(1500.0);
    Serial.feed("?\n");
    tp_loop();
    tp_loop();
    mock_tau_ticks = -1.0;
    tp_loop();
    mock_tau_ticks = 1000.0;
    mock_stuck_high = true;
    tp_loop();
    fputs(Serial.take().c_str(), stdout);
    return 0;
  }
  test_framing();
  test_one_charge_takes_tau_ln2();
  test_timeout_and_stuck_pin();
  test_readings_are_framed_averages();
  test_timeouts_and_errors_have_their_own_codes();
  test_commands();
  printf(failures ? "%d check(s) failed\n" : "all checks passed\n", failures);
  return failures ? 1 : 0;
}
