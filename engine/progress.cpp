#include "engine/progress.h"

#include <algorithm>
#include <cstdio>
#include <unistd.h>

namespace imr::engine {

Progress::Progress(std::size_t cells, std::size_t instances, long steps_per_instance, bool quiet, std::string label)
    : cells_(cells), steps_(steps_per_instance), label_(std::move(label)), quiet_(quiet), tty_(isatty(2) == 1), instances_(instances),
      start_(Clock::now()), last_(start_) {}

void Progress::instance_done(bool cell_finished, long long steps_executed) {
  if (cell_finished) ++cells_done_;
  ++instances_done_;
  if (quiet_) return;
  const auto now = Clock::now();
  const auto period = tty_ ? std::chrono::milliseconds(200) : std::chrono::milliseconds(5000);
  if (now - last_ < period) return;
  std::unique_lock lock(print_, std::try_to_lock);
  if (!lock.owns_lock() || now - last_ < period) return;
  last_ = now;
  report(false, steps_executed);
}

void Progress::unplan(std::size_t instances) { instances_ -= instances; }

void Progress::finish(long long steps_executed) {
  if (quiet_) return;
  std::lock_guard lock(print_);
  report(true, steps_executed);
}

void Progress::report(bool final, long long steps_executed) {
  const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
  const std::size_t planned = instances_.load(), done = std::min(instances_done_.load(), planned);
  const double frac = planned ? double(done) / double(planned) : 1.0;
  const double rate = elapsed > 0 ? double(steps_executed) / elapsed : 0;
  const double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0;
  const double steps_done = double(done) * double(steps_), steps_planned = double(planned) * double(steps_);
  if (tty_) {
    constexpr int width = 30;
    const int filled = int(frac * width + 0.5);
    std::string bar(std::size_t(filled), '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r%s[%s] %zu/%zu cells  %.3g/%.3g instance-steps  %.3g/s  %s %.0f s   ", label_.c_str(), bar.c_str(),
                 cells_done_.load(), cells_, steps_done, steps_planned, rate, final ? "took" : "ETA",
                 final ? elapsed : eta);
    if (final) std::fputc('\n', stderr);
  } else {
    std::fprintf(stderr, "imrobust: %s%zu/%zu cells, %.3g of %.3g planned instance-steps done, %.3g instance-steps/s, %s %.0f s\n",
                 label_.c_str(), cells_done_.load(), cells_, steps_done, steps_planned, rate, final ? "took" : "ETA",
                 final ? elapsed : eta);
  }
  std::fflush(stderr);
}

}  // namespace imr::engine
