// Progress on stderr: a bar on a terminal, plain periodic lines otherwise,
// nothing when quiet. Reported from whichever worker finishes an instance;
// a try-lock keeps workers from queueing behind the printer. The plan may
// shrink while the run goes (an adaptive study stops sampling decided
// cells): the line counts instance-steps done against those still planned,
// so the ETA is of the work left, never of work that will not run.
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>

namespace imr::engine {

class Progress {
 public:
  Progress(std::size_t cells, std::size_t instances, long steps_per_instance, bool quiet, std::string label = "");
  void instance_done(bool cell_finished, long long steps_executed);
  // `instances` of the plan will not run after all.
  void unplan(std::size_t instances);
  void finish(long long steps_executed);

 private:
  void report(bool final, long long steps_executed);
  using Clock = std::chrono::steady_clock;
  std::size_t cells_;
  long steps_;
  std::string label_;
  bool quiet_, tty_;
  std::atomic<std::size_t> cells_done_{0}, instances_done_{0}, instances_{0};
  Clock::time_point start_, last_;
  std::mutex print_;
};

}  // namespace imr::engine
