/* csc-teleop — ThreadSanitizer builds only (CSC_SANITIZER=thread): pthread_mutex_clocklock
 * made visible to TSan.
 *
 * libfastrtps (Debian 12, built with GCC 12 against glibc 2.36) locks its timed mutexes
 * (std::timed_mutex / std::recursive_timed_mutex::try_lock_for/_until, e.g. the RTPS reader's
 * and writer's mutexes) through pthread_mutex_clocklock, which clang 14's TSan runtime does not
 * intercept (pthread_mutex_timedlock it does). TSan then misses those acquisitions but sees the
 * matching unlocks: "unlock of an unlocked mutex" by the dozen, a lock held by one thread
 * taken for free, and from there false lock-order inversions and data races wherever our code
 * runs under such a lock (the vendors' listener callbacks).
 *
 * This definition in the executable takes the place of glibc's for every library (the
 * executable comes first in symbol lookup, as TSan's own interceptors do): it locks through
 * pthread_mutex_timedlock, which TSan intercepts, with the same deadline expressed on
 * CLOCK_REALTIME. Only the timeout's clock differs (a realtime clock step during the wait would
 * shorten or lengthen it), which matters to no test. Linked by every consumer of the Fast DDS
 * backend (src/transport/fastdds/CMakeLists.txt); never part of a normal build.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <pthread.h>
#include <time.h>

int pthread_mutex_clocklock(pthread_mutex_t* m, clockid_t clock, const struct timespec* abstime) {
  if (clock == CLOCK_REALTIME) return pthread_mutex_timedlock(m, abstime);
  if (clock != CLOCK_MONOTONIC) return EINVAL; /* glibc accepts these two clocks only */
  struct timespec now_c, now_r, rt;
  clock_gettime(CLOCK_MONOTONIC, &now_c);
  clock_gettime(CLOCK_REALTIME, &now_r);
  long long left_ns = (long long)(abstime->tv_sec - now_c.tv_sec) * 1000000000LL + (abstime->tv_nsec - now_c.tv_nsec);
  if (left_ns < 0) left_ns = 0;
  long long at = (long long)now_r.tv_nsec + left_ns % 1000000000LL;
  rt.tv_sec = now_r.tv_sec + (time_t)(left_ns / 1000000000LL) + (time_t)(at / 1000000000LL);
  rt.tv_nsec = (long)(at % 1000000000LL);
  return pthread_mutex_timedlock(m, &rt);
}
