// Host unit tests of the tpsense core against the mock Arduino API.
// Run with no argument: every check, exit status 1 on a failure. With "frames": print the
// lines a short session produces (for the Python parser to read back). With "resolution":
// print true and measured delays (µs) of charges 1 µs and 0.25 µs apart.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <string>

#include "Arduino.h"
#include "tpsense_core.h"
#include "tpsense_platform.h"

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

static const double kTickUs = 0.0625;
// The settle wait (7 time constants) leaves 0.1 % of the charge, which shortens both edges by
// 0.1 % of a time constant: a scale calibration takes up.
static const double kResidual = 0.0015;

static void reset(double tau) {
  mock_tau_ticks = tau;
  mock_threshold_rise = mock_threshold_fall = 0.5;
  mock_stuck_high = false;
  tp_setup();
  Serial.take();
}

static std::string expected_frame(unsigned long sequence, const char *body) {
  char head[192];
  snprintf(head, sizeof head, "TP,2,%lu,%s", sequence, body);
  unsigned sum = 0;
  for (const char *c = head; *c; c++) sum ^= (unsigned char)*c;
  char out[224];
  snprintf(out, sizeof out, "$%s*%02X\n", head, sum);
  return out;
}

// The mean delay of one reading as the host computes it: (rise + fall) / 2 less the latency.
static double reading_us(double true_us, unsigned cycles) {
  reset(true_us / kTickUs / log(2.0));
  tp_state.cycles = (uint16_t)cycles;
  tp_loop();
  std::string out = Serial.take();
  unsigned long seq, board_us, rise, fall, n;
  if (sscanf(out.c_str(), "$TP,2,%lu,R,%lu,%lu,%lu,%lu*", &seq, &board_us, &rise, &fall,
             &n) != 5) {
    printf("not a reading: %s\n", out.c_str());
    return NAN;
  }
  return ((rise + fall) / 2.0 / n - TP_LATENCY_TICKS) * kTickUs;
}

static void test_framing() {
  char line[64];
  size_t n = tp_frame(line, sizeof line, 7, "R,5,100,99,4");
  CHECK(std::string(line) == expected_frame(7, "R,5,100,99,4"), "got %s", line);
  CHECK(n == strlen(line), "length %zu", n);
  char tiny[10];
  CHECK(tp_frame(tiny, sizeof tiny, 7, "R,100,4") == 0, "a frame that does not fit");
}

static void test_one_charge_times_both_edges() {
  reset(1000.0);
  uint32_t rise = 0, fall = 0;
  CHECK(tp_measure_once(100000, &rise, &fall) == TP_OK, "a charge");
  double expected = 1000.0 * log(2.0) + TP_LATENCY_TICKS;
  CHECK(fabs(rise - expected) <= 1.0, "rise %lu ticks, expected %.1f", (unsigned long)rise,
        expected);
  CHECK(fabs(fall - expected) <= 2.0, "fall %lu ticks, expected %.1f", (unsigned long)fall,
        expected);
  CHECK(mock_interrupts_off == 0, "interrupts left off");
}

static void test_delays_a_microsecond_apart_read_a_microsecond_apart() {
  // A polling loop as costly as the R3's (67 cycles): hardware capture does not see it.
  mock_cost_ticks = 67.0;
  double previous = NAN;
  for (double true_us = 10.0; true_us <= 12.0; true_us += 1.0) {
    double read = reading_us(true_us, 16);
    CHECK(fabs(read - true_us) <= kTickUs + kResidual * true_us, "%.2f µs reads %.4f µs",
          true_us, read);
    if (!isnan(previous))
      CHECK(fabs(read - previous - 1.0) <= kTickUs, "step %.4f µs", read - previous);
    previous = read;
  }
  for (double true_us = 5.0; true_us <= 6.0; true_us += 0.25) {
    double read = reading_us(true_us, 16);
    CHECK(fabs(read - true_us) <= kTickUs + kResidual * true_us, "%.2f µs reads %.4f µs",
          true_us, read);
  }
  mock_cost_ticks = 40.0;
}

static void test_both_edges_cancel_a_threshold_shift() {
  // 0.1 V higher on a 5 V supply: the rise alone lengthens about 6 %, the mean of both edges
  // stays within one tick.
  reset(2000.0);
  uint32_t rise0, fall0, rise1, fall1;
  tp_measure_once(100000, &rise0, &fall0);
  mock_threshold_rise = mock_threshold_fall = 0.52;
  tp_measure_once(100000, &rise1, &fall1);
  double rise_change = (double)rise1 / rise0 - 1.0;
  double both_change = (double)(rise1 + fall1) / (rise0 + fall0) - 1.0;
  CHECK(rise_change > 0.05, "rise alone changes %.4f", rise_change);
  CHECK(fabs(both_change) < 0.002, "both edges change %.4f", both_change);
}

static void test_the_start_phase_is_dithered() {
  reset(100.0);
  uint32_t rise, fall, gaps[63];
  for (int i = 0; i < 64; i++) tp_measure_once(100000, &rise, &fall);
  int distinct = 0;
  for (int i = 0; i < 63; i++) {
    gaps[i] = mock_rising_starts[i + 1] - mock_rising_starts[i];
    bool seen = false;
    for (int j = 0; j < i; j++) seen = seen || gaps[j] / 16 == gaps[i] / 16;  // whole µs
    distinct += !seen;
  }
  CHECK(distinct >= 30, "only %d different µs gaps between 64 charges", distinct);
}

static void test_timeout_and_stuck_pin() {
  uint32_t rise, fall;
  reset(-1.0);
  CHECK(tp_measure_once(5000, &rise, &fall) == TP_TIMEOUT, "no crossing is a timeout");
  CHECK(mock_interrupts_off == 0, "interrupts left off after a timeout");
  reset(1000.0);
  mock_stuck_high = true;
  CHECK(tp_measure_once(5000, &rise, &fall) == TP_STUCK_HIGH, "a pin that stays high");
}

static void test_readings_are_framed_sums_with_a_board_time() {
  reset(2000.0);
  tp_loop();
  tp_loop();
  std::string out = Serial.take();
  unsigned long seq, board_us, rise, fall, cycles, seq2, board_us2;
  int n = sscanf(out.c_str(), "$TP,2,%lu,R,%lu,%lu,%lu,%lu*", &seq, &board_us, &rise, &fall,
                 &cycles);
  CHECK(n == 5 && seq == 0 && cycles == TP_DEFAULT_CYCLES, "first line %s", out.c_str());
  double expected = 2000.0 * log(2.0) + TP_LATENCY_TICKS, tolerance = 1.0 + kResidual * 2000;
  CHECK(fabs((double)rise / cycles - expected) <= tolerance, "rise %f", (double)rise / cycles);
  CHECK(fabs((double)fall / cycles - expected) <= tolerance, "fall %f", (double)fall / cycles);
  size_t second = out.find('\n') + 1;
  n = sscanf(out.c_str() + second, "$TP,2,%lu,R,%lu,", &seq2, &board_us2);
  CHECK(n == 2 && seq2 == 1, "second line %s", out.c_str() + second);
  // 16 charges of 2 × 7 time constants each, at least, between the two readings.
  CHECK(board_us2 - board_us >= 16 * 14 * 2000 * kTickUs, "board times %lu, %lu", board_us,
        board_us2);
  char body[64];
  snprintf(body, sizeof body, "R,%lu,%lu,%lu,%lu", board_us, rise, fall, cycles);
  CHECK(out.substr(0, second) == expected_frame(0, body), "checksum of %s", out.c_str());
}

static void test_timeouts_and_errors_have_their_own_codes() {
  reset(-1.0);
  tp_loop();
  std::string out = Serial.take();
  CHECK(out.rfind("$TP,2,0,T,0,160000*", 0) == 0, "timeout line %s", out.c_str());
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
                                    ",unit_ns=62.500,cycles=16,send=4,receive=8,"
                                    "timeout_us=10000,timing=capture,edges=both,"
                                    "latency_ticks=1"), 0) == 0,
        "info reply %s", out.c_str());
  Serial.feed("N1024\n");
  tp_loop();
  out = Serial.take();
  CHECK(out.find("cycles=1024,") != std::string::npos, "after N1024: %s", out.c_str());
  CHECK(out.find('\n') < TP_OUT_MAX, "the longest info line fits: %s", out.c_str());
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
  if (argc > 1 && strcmp(argv[1], "resolution") == 0) {
    mock_cost_ticks = 67.0;
    for (double us = 10.0; us <= 12.0; us += 0.25) printf("%.2f %.4f\n", us, reading_us(us, 16));
    return 0;
  }
  test_framing();
  test_one_charge_times_both_edges();
  test_delays_a_microsecond_apart_read_a_microsecond_apart();
  test_both_edges_cancel_a_threshold_shift();
  test_the_start_phase_is_dithered();
  test_timeout_and_stuck_pin();
  test_readings_are_framed_sums_with_a_board_time();
  test_timeouts_and_errors_have_their_own_codes();
  test_commands();
  printf(failures ? "%d check(s) failed\n" : "all checks passed\n", failures);
  return failures ? 1 : 0;
}
