/* The call log of a fake vendor library: one line per call in the file $CSC_FAKE_VENDOR_LOG
 * (appended; reopened when the variable names another file, as a test may change it between
 * devices; nothing recorded when unset). Thread-safe: a vendor's servo thread records too. */
#ifndef CSC_FAKE_VENDOR_CALL_LOG_H
#define CSC_FAKE_VENDOR_CALL_LOG_H

#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static FILE* g_log;
static char g_log_path[1024];
static pthread_mutex_t g_log_mu = PTHREAD_MUTEX_INITIALIZER;

static void reopen_log(void) {
  const char* path = getenv("CSC_FAKE_VENDOR_LOG");
  if (path == NULL) path = "";
  if (g_log != NULL && strcmp(path, g_log_path) == 0) return;
  if (g_log != NULL) fclose(g_log);
  g_log = NULL;
  snprintf(g_log_path, sizeof g_log_path, "%s", path);
  if (path[0] != 0) g_log = fopen(path, "a");
}

static void record(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
static void record(const char* fmt, ...) {
  pthread_mutex_lock(&g_log_mu);
  reopen_log();
  if (g_log != NULL) {
    va_list ap;
    va_start(ap, fmt);
    vfprintf(g_log, fmt, ap);
    va_end(ap);
    fputc('\n', g_log);
    fflush(g_log);
  }
  pthread_mutex_unlock(&g_log_mu);
}

#endif /* CSC_FAKE_VENDOR_CALL_LOG_H */
