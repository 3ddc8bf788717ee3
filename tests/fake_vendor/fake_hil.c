/* A fake Quanser HIL library (libhil.so) for the quanser_qube_servo2 driver's tests: the HIL
 * calls the driver makes, with the Quanser SDK's documented signatures, recorded one per line
 * in the file $CSC_FAKE_VENDOR_LOG (appended; nothing recorded when unset):
 *
 *   hil_open <type> <id>          hil_set_encoder_counts <ch> <counts>
 *   hil_write_analog <ch> <V>     hil_write_digital <ch> <0|1>
 *   hil_watchdog_set_analog_expiration_state <ch> <V>
 *   hil_watchdog_set_digital_expiration_state <ch> <state>
 *   hil_watchdog_start <s>  hil_watchdog_stop  hil_watchdog_clear  watchdog_expired
 *   hil_task_create_reader encoder <ch> other <ch>   hil_task_set_buffer_overflow_mode <m>
 *   hil_task_start <clock> <Hz> <samples>   hil_task_stop   hil_task_delete   hil_close
 *
 * The motor: its encoder turns at 100 counts/s per volt applied (no dynamics) while the
 * amplifier is enabled, integrated on CLOCK_MONOTONIC; the tachometer (other channel 14000)
 * reads that rate. The watchdog expires when not reloaded for its timeout: the outputs go to
 * their expiration states (0 V, amplifier off) and hil_watchdog_reload returns 0 until cleared.
 * A task's hil_task_read blocks until the task's next sample time (start + k/frequency).
 * Faults on demand: $CSC_FAKE_HIL_FAIL=open makes hil_open fail (no such board).
 */
#define _GNU_SOURCE
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "call_log.h"

#define EXPORT __attribute__((visibility("default")))
#define COUNTS_PER_S_PER_V 100.0
#define FAKE_ERROR_NO_BOARD (-1234)

typedef int t_error;
typedef struct tag_card* t_card;
typedef struct tag_task* t_task;
typedef unsigned int t_uint32;
typedef int t_int32;
typedef char t_boolean;

struct tag_card {
  int open;
};
struct tag_task {
  long long start_ns, period_ns, k;
};

static struct tag_card g_card;
static struct tag_task g_task;
static double g_voltage, g_counts, g_expire_V;
static int g_amp, g_expire_digital;
static long long g_last_ns, g_wd_reload_ns, g_wd_timeout_ns;
static int g_wd_running, g_wd_expired;


static long long now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (long long)t.tv_sec * 1000000000LL + t.tv_nsec;
}

/* Advances the motor to now, expiring the watchdog on the way if it is due. */
static void advance(void) {
  const long long now = now_ns();
  if (g_wd_running && !g_wd_expired && now - g_wd_reload_ns > g_wd_timeout_ns) {
    const long long at = g_wd_reload_ns + g_wd_timeout_ns;
    if (g_amp) g_counts += COUNTS_PER_S_PER_V * g_voltage * (double)(at - g_last_ns) * 1e-9;
    g_last_ns = at;
    g_wd_expired = 1;
    g_voltage = g_expire_V;
    g_amp = g_expire_digital != 0;
    record("watchdog_expired");
  }
  if (g_amp) g_counts += COUNTS_PER_S_PER_V * g_voltage * (double)(now - g_last_ns) * 1e-9;
  g_last_ns = now;
}

EXPORT t_error hil_open(const char* type, const char* id, t_card* card) {
  record("hil_open %s %s", type, id);
  const char* fail = getenv("CSC_FAKE_HIL_FAIL");
  if (fail != NULL && strcmp(fail, "open") == 0) return FAKE_ERROR_NO_BOARD;
  g_card.open = 1;
  g_last_ns = now_ns();
  *card = &g_card;
  return 0;
}
EXPORT t_error hil_close(t_card card) {
  record("hil_close");
  card->open = 0;
  return 0;
}
EXPORT int msg_get_error_message(const char* locale, t_error e, char* buf, size_t n) {
  (void)locale;
  snprintf(buf, n, "%s", e == FAKE_ERROR_NO_BOARD ? "fake HIL: no board of that type and identifier" : "fake HIL: error");
  return 0;
}
EXPORT t_error hil_set_encoder_counts(t_card c, const t_uint32* ch, t_uint32 n, const t_int32* counts) {
  (void)c;
  for (t_uint32 i = 0; i < n; ++i) record("hil_set_encoder_counts %u %d", ch[i], counts[i]);
  advance();
  g_counts = counts[0];
  return 0;
}
EXPORT t_error hil_read_encoder(t_card c, const t_uint32* ch, t_uint32 n, t_int32* out) {
  (void)c;
  (void)ch;
  advance();
  for (t_uint32 i = 0; i < n; ++i) out[i] = (t_int32)floor(g_counts);
  return 0;
}
EXPORT t_error hil_read_other(t_card c, const t_uint32* ch, t_uint32 n, double* out) {
  (void)c;
  (void)ch;
  advance();
  for (t_uint32 i = 0; i < n; ++i) out[i] = g_amp ? COUNTS_PER_S_PER_V * g_voltage : 0.0;
  return 0;
}
EXPORT t_error hil_write_analog(t_card c, const t_uint32* ch, t_uint32 n, const double* v) {
  (void)c;
  advance();
  for (t_uint32 i = 0; i < n; ++i) record("hil_write_analog %u %.17g", ch[i], v[i]);
  if (!g_wd_expired) g_voltage = v[0];
  return 0;
}
EXPORT t_error hil_write_digital(t_card c, const t_uint32* ch, t_uint32 n, const t_boolean* v) {
  (void)c;
  advance();
  for (t_uint32 i = 0; i < n; ++i) record("hil_write_digital %u %d", ch[i], (int)v[i]);
  if (!g_wd_expired) g_amp = v[0] != 0;
  return 0;
}
EXPORT t_error hil_watchdog_set_analog_expiration_state(t_card c, const t_uint32* ch, t_uint32 n, const double* v) {
  (void)c;
  for (t_uint32 i = 0; i < n; ++i) record("hil_watchdog_set_analog_expiration_state %u %.17g", ch[i], v[i]);
  g_expire_V = v[0];
  return 0;
}
EXPORT t_error hil_watchdog_set_digital_expiration_state(t_card c, const t_uint32* ch, t_uint32 n, const int* s) {
  (void)c;
  for (t_uint32 i = 0; i < n; ++i) record("hil_watchdog_set_digital_expiration_state %u %d", ch[i], s[i]);
  g_expire_digital = s[0] == 1; /* DIGITAL_STATE_HIGH */
  return 0;
}
EXPORT t_error hil_watchdog_start(t_card c, double timeout_s) {
  (void)c;
  record("hil_watchdog_start %.6g", timeout_s);
  advance();
  g_wd_timeout_ns = (long long)llround(timeout_s * 1e9);
  g_wd_reload_ns = now_ns();
  g_wd_running = 1;
  g_wd_expired = 0;
  return 0;
}
EXPORT t_error hil_watchdog_reload(t_card c) {
  (void)c;
  advance();
  if (g_wd_expired) return 0;
  g_wd_reload_ns = now_ns();
  return 1;
}
EXPORT t_error hil_watchdog_stop(t_card c) {
  (void)c;
  record("hil_watchdog_stop");
  g_wd_running = 0;
  return 0;
}
EXPORT t_error hil_watchdog_clear(t_card c) {
  (void)c;
  record("hil_watchdog_clear");
  g_wd_expired = 0;
  return 0;
}
EXPORT t_error hil_task_create_reader(t_card c, t_uint32 samples, const t_uint32* ai, t_uint32 nai, const t_uint32* enc,
                                      t_uint32 nenc, const t_uint32* di, t_uint32 ndi, const t_uint32* other,
                                      t_uint32 nother, t_task* task) {
  (void)c;
  (void)samples;
  (void)ai;
  (void)di;
  if (nai != 0 || ndi != 0 || nenc != 1 || nother != 1) return -1;
  record("hil_task_create_reader encoder %u other %u", enc[0], other[0]);
  memset(&g_task, 0, sizeof g_task);
  *task = &g_task;
  return 0;
}
EXPORT t_error hil_task_set_buffer_overflow_mode(t_task t, int mode) {
  (void)t;
  record("hil_task_set_buffer_overflow_mode %d", mode);
  return 0;
}
EXPORT t_error hil_task_start(t_task t, int clock, double hz, t_int32 samples) {
  record("hil_task_start %d %.6g %d", clock, hz, samples);
  t->period_ns = (long long)llround(1e9 / hz);
  t->start_ns = now_ns();
  t->k = 0;
  return 0;
}
EXPORT t_error hil_task_read(t_task t, t_uint32 n, double* ai, t_int32* enc, t_boolean* di, double* other) {
  (void)ai;
  (void)di;
  if (n != 1 || t->period_ns == 0) return -1;
  const long long at = t->start_ns + (++t->k) * t->period_ns;
  struct timespec d = {(time_t)(at / 1000000000LL), (long)(at % 1000000000LL)};
  clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &d, NULL);
  advance();
  enc[0] = (t_int32)floor(g_counts);
  other[0] = g_amp ? COUNTS_PER_S_PER_V * g_voltage : 0.0;
  return 1;
}
EXPORT t_error hil_task_stop(t_task t) {
  (void)t;
  record("hil_task_stop");
  return 0;
}
EXPORT t_error hil_task_delete(t_task t) {
  (void)t;
  record("hil_task_delete");
  return 0;
}
