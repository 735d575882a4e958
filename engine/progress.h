// Progress on stderr: a bar on a terminal, plain periodic lines otherwise,
// nothing when quiet. Reported from whichever worker finishes an instance;
// a try-lock keeps workers from queueing behind the printer.
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

namespace imr::engine {

class Progress {
 public:
  Progress(std::size_t cells, std::size_t instances, bool quiet);
  void instance_done(bool cell_finished, long long steps_executed);
  void finish(long long steps_executed);

 private:
  void report(bool final, long long steps_executed);
  using Clock = std::chrono::steady_clock;
  std::size_t cells_, instances_;
  bool quiet_, tty_;
  std::atomic<std::size_t> cells_done_{0}, instances_done_{0};
  Clock::time_point start_, last_;
  std::mutex print_;
};

}  // namespace imr::engine
