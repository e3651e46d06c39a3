// A std::chrono clock of the calling thread's CPU time: what one core spends on the
// work, without the time the thread waits for a core on a loaded machine. Front-end
// stage times use it, since the camera-rate budget is one core's.
#pragma once

#include <chrono>
#include <ctime>

namespace skinmap {

struct ThreadCpuClock {
  using duration = std::chrono::nanoseconds;
  using rep = duration::rep;
  using period = duration::period;
  using time_point = std::chrono::time_point<ThreadCpuClock>;
  static constexpr bool is_steady = true;

  static time_point now() noexcept {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return time_point(duration(static_cast<rep>(t.tv_sec) * 1000000000 + t.tv_nsec));
  }
};

}  // namespace skinmap
