// Built only in a ThreadSanitizer tree (ASE_SANITIZE=thread, CMakeLists.txt):
// pthread_mutex_clocklock for clang 14's TSan, which intercepts
// pthread_mutex_timedlock but not pthread_mutex_clocklock. libstdc++ 12 locks
// a std::timed_mutex with a deadline through pthread_mutex_clocklock (as Fast
// DDS 2.9 does on every write, StatelessWriter::send_nts, and in its type
// object factory); TSan then sees the unlock without the lock and reports
// "unlock of an unlocked mutex" at the first DDS participant. This definition
// in the program (it is exported to the shared libraries that call it, and
// -Wl,--undefined pulls it in) turns the deadline on the given clock into
// one on CLOCK_REALTIME and calls the intercepted pthread_mutex_timedlock, so
// TSan sees every lock. A jump of the real-time clock during the wait would
// move the deadline: acceptable in a test tree, never shipped.
#include <pthread.h>
#include <time.h>

extern "C" int pthread_mutex_clocklock(pthread_mutex_t* mutex, clockid_t clock, const struct timespec* deadline) {
  if (clock == CLOCK_REALTIME) return pthread_mutex_timedlock(mutex, deadline);
  timespec now_clock{}, now_real{};
  clock_gettime(clock, &now_clock);
  clock_gettime(CLOCK_REALTIME, &now_real);
  long long ns = (static_cast<long long>(deadline->tv_sec) - now_clock.tv_sec) * 1000000000LL +
                 (deadline->tv_nsec - now_clock.tv_nsec);
  if (ns < 0) ns = 0;
  ns += now_real.tv_nsec;
  timespec real{};
  real.tv_sec = now_real.tv_sec + static_cast<time_t>(ns / 1000000000LL);
  real.tv_nsec = static_cast<long>(ns % 1000000000LL);
  return pthread_mutex_timedlock(mutex, &real);
}
