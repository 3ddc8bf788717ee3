/* A fake OpenHaptics HD library (libHD.so) for the geomagic_touch driver's tests: the calls the
 * driver makes, with OpenHaptics' documented signatures and values, recorded one per line in
 * the file $CSC_FAKE_VENDOR_LOG (appended; nothing recorded when unset):
 *
 *   hdInitDevice default | hdInitDevice <name>     hdMakeCurrentDevice <h>
 *   hdEnable 0x4000     hdSetSchedulerRate <hz>     hdScheduleAsynchronous <priority>
 *   hdStartScheduler    frame <k> <fx> <fy> <fz>   (every frame that set a force)
 *   hdStopScheduler     hdUnschedule <handle>      hdDisableDevice <h>
 *
 * The scheduler is a thread calling the scheduled callback every 1/rate s (absolute
 * deadlines). The stylus follows a script of the frame index k (no dynamics):
 *   position_x = A·sin(2π f k/rate) mm, velocity_x its derivative (mm/s), y = z = 0,
 *   buttons = $CSC_FAKE_HD_BUTTONS (default 1: button 1, the deadman, held),
 * with A = 20 mm, f = 0.5 Hz. The nominal maximum force is 3.3 N.
 * Faults on demand: $CSC_FAKE_HD_FAIL=init makes hdInitDevice fail (HD_COMM_ERROR);
 * $CSC_FAKE_HD_STALL_AFTER=N makes the scheduler stop calling back after N frames (a servo
 * loop that died).
 */
#define _GNU_SOURCE
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "call_log.h"

#define EXPORT __attribute__((visibility("default")))

typedef unsigned int HHD;
typedef unsigned int HDenum;
typedef unsigned int HDerror;
typedef unsigned int HDCallbackCode;
typedef unsigned long HDSchedulerHandle;
typedef unsigned short HDushort;
typedef unsigned long HDulong;
typedef struct {
  HDerror errorCode;
  int internalErrorCode;
  HHD hHD;
} HDErrorInfo;
typedef HDCallbackCode (*HDSchedulerCallback)(void*);

#define FAKE_AMPLITUDE_MM 20.0
#define FAKE_FREQUENCY_HZ 0.5
#define HD_COMM_ERROR 0x0201
#define HD_ILLEGAL_END 0x0205

/* The error stack is the library's, shared by its threads: the driver checks it after its
 * set-up calls (its own thread) and after every frame (the scheduler thread), so it is locked
 * as a thread-safe library would. */
static HDErrorInfo g_error;
static pthread_mutex_t g_error_mu = PTHREAD_MUTEX_INITIALIZER;
static HDulong g_rate = 1000;
static HDSchedulerCallback g_cb;
static void* g_cb_data;
static pthread_t g_thread;
static _Atomic int g_running; /* written by hdStart/StopScheduler, read by the scheduler thread */
static unsigned long g_frame; /* index of the frame in progress, from 1 */
static int g_in_frame;
static double g_force[3];
static int g_force_set;


static void set_error(HDerror code, int internal) {
  pthread_mutex_lock(&g_error_mu);
  g_error.errorCode = code;
  g_error.internalErrorCode = internal;
  pthread_mutex_unlock(&g_error_mu);
}

EXPORT HHD hdInitDevice(const char* name) {
  record("hdInitDevice %s", name ? name : "default");
  const char* fail = getenv("CSC_FAKE_HD_FAIL");
  if (fail != NULL && strcmp(fail, "init") == 0) {
    set_error(HD_COMM_ERROR, 42);
    return 0xFFFFFFFFu;
  }
  return 1;
}
EXPORT void hdMakeCurrentDevice(HHD h) { record("hdMakeCurrentDevice %u", h); }
EXPORT void hdDisableDevice(HHD h) { record("hdDisableDevice %u", h); }
EXPORT HDErrorInfo hdGetError(void) {
  pthread_mutex_lock(&g_error_mu);
  HDErrorInfo e = g_error; /* the oldest error, then the stack is empty */
  memset(&g_error, 0, sizeof g_error);
  pthread_mutex_unlock(&g_error_mu);
  return e;
}
EXPORT const char* hdGetErrorString(HDerror code) {
  return code == HD_COMM_ERROR ? "fake HD: communication with the device failed" : "fake HD: error";
}
EXPORT void hdEnable(HDenum cap) { record("hdEnable 0x%04x", cap); }
EXPORT void hdSetSchedulerRate(HDulong hz) {
  record("hdSetSchedulerRate %lu", hz);
  g_rate = hz;
}
EXPORT HDSchedulerHandle hdScheduleAsynchronous(HDSchedulerCallback cb, void* data, HDushort priority) {
  record("hdScheduleAsynchronous %u", (unsigned)priority);
  g_cb = cb;
  g_cb_data = data;
  return 7;
}
EXPORT void hdUnschedule(HDSchedulerHandle h) {
  record("hdUnschedule %lu", h);
  g_cb = NULL;
}

static void* scheduler(void* arg) {
  (void)arg;
  const char* stall = getenv("CSC_FAKE_HD_STALL_AFTER");
  const unsigned long stall_after = stall ? strtoul(stall, NULL, 10) : 0;
  const long long period = 1000000000LL / (long long)g_rate;
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  long long next = (long long)t.tv_sec * 1000000000LL + t.tv_nsec;
  unsigned long k = 0;
  while (g_running) {
    next += period;
    struct timespec d = {(time_t)(next / 1000000000LL), (long)(next % 1000000000LL)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &d, NULL);
    if (!g_running) break;
    if (stall_after > 0 && k >= stall_after) continue;
    if (g_cb != NULL) {
      g_frame = ++k;
      if (g_cb(g_cb_data) == 0) g_cb = NULL; /* HD_CALLBACK_DONE */
    }
  }
  return NULL;
}
EXPORT void hdStartScheduler(void) {
  record("hdStartScheduler");
  g_running = 1;
  pthread_create(&g_thread, NULL, scheduler, NULL);
}
EXPORT void hdStopScheduler(void) {
  record("hdStopScheduler");
  if (g_running) {
    g_running = 0;
    pthread_join(g_thread, NULL);
  }
}

EXPORT void hdBeginFrame(HHD h) {
  (void)h;
  g_in_frame = 1;
  g_force_set = 0;
}
EXPORT void hdEndFrame(HHD h) {
  (void)h;
  if (!g_in_frame) set_error(HD_ILLEGAL_END, 0);
  g_in_frame = 0;
  if (g_force_set) record("frame %lu %.17g %.17g %.17g", g_frame, g_force[0], g_force[1], g_force[2]);
}
EXPORT void hdGetDoublev(HDenum what, double* out) {
  const double w = 2 * M_PI * FAKE_FREQUENCY_HZ, t = (double)g_frame / (double)g_rate;
  switch (what) {
    case 0x2050: /* HD_CURRENT_POSITION, mm */
      out[0] = FAKE_AMPLITUDE_MM * sin(w * t);
      out[1] = out[2] = 0;
      break;
    case 0x2051: /* HD_CURRENT_VELOCITY, mm/s */
      out[0] = FAKE_AMPLITUDE_MM * w * cos(w * t);
      out[1] = out[2] = 0;
      break;
    case 0x2603: /* HD_NOMINAL_MAX_FORCE, N */
      record("hdGetDoublev 0x2603");
      out[0] = 3.3;
      break;
    default:
      out[0] = 0;
  }
}
EXPORT void hdGetIntegerv(HDenum what, int* out) {
  if (what == 0x2000) { /* HD_CURRENT_BUTTONS */
    const char* b = getenv("CSC_FAKE_HD_BUTTONS");
    *out = b ? atoi(b) : 1;
  } else {
    *out = 0;
  }
}
EXPORT void hdSetDoublev(HDenum what, const double* v) {
  if (what == 0x2700) { /* HD_CURRENT_FORCE, N */
    g_force[0] = v[0];
    g_force[1] = v[1];
    g_force[2] = v[2];
    g_force_set = 1;
  }
}
