// Dynamic instruction count of the timed time loops, without hardware
// counters (none in this VM) and without valgrind (which has no AVX-512):
// the loop runs in a child that this process single-steps with ptrace,
// recording every instruction address executed.
//
//   itrace LANE KIND VARIANT PLANT STEPS [--seq]
//     LANE    f64x1 f64x8 f64x16 f32x16 f32x32
//     KIND    loop | folded   (imr_loop_<lane>_<afo|nafo> or imr_folded_<lane>_afo)
//     VARIANT afo robust_afo nafo;  PLANT hold<terms> | rk4x<n> (folded: the
//     default's, DriveConfig{}, whatever PLANT says)
//   prints "fn <symbol>" then "<offset> <count>" per executed address, offset
//   from the symbol (negative or beyond its end: outside it, e.g. memcpy);
//   --seq prints the offsets in execution order instead. bench/compare runs
//   it for two step counts and takes the difference (per-step counts).
#include <signal.h>
#include <sys/ptrace.h>
#include <sys/user.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "bench/common.h"
#include "bench/hot_loops.h"

using namespace imr;
using namespace imr::bench;

namespace {

Variant parse_variant(const std::string& s) {
  for (Variant v : kVariants)
    if (s == variant_name(v)) return v;
  std::fprintf(stderr, "unknown variant %s\n", s.c_str());
  std::exit(2);
}

PlantSetting parse_plant(const std::string& s) {
  if (s.rfind("rk4x", 0) == 0) return {PlantMethod::rk4, std::atoi(s.c_str() + 4), 12};
  if (s.rfind("hold", 0) == 0) return {PlantMethod::exact_hold, 4, std::atoi(s.c_str() + 4)};
  std::fprintf(stderr, "unknown plant %s\n", s.c_str());
  std::exit(2);
}

template <class L>
[[noreturn]] void child(bool folded, Variant v, const PlantSetting& ps, long steps, int fd) {
  const DriveConfig cfg = variant_config(v, ps);
  Block<L> b = population_block<L>(v, 0, cfg.Ts);
  const LoopFn<L> fn = folded ? Loops<L>::folded() : Loops<L>::get(variant_kind(v));
  fn(b, cfg, 0, 64);  // past the first samples, caches and pages warm
  const std::uintptr_t addr = reinterpret_cast<std::uintptr_t>(fn);
  if (write(fd, &addr, sizeof addr) != sizeof addr) _exit(3);
  ptrace(PTRACE_TRACEME, 0, nullptr, nullptr);
  raise(SIGSTOP);
  fn(b, cfg, 64, steps);
  raise(SIGSTOP);
  _exit(0);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: itrace LANE loop|folded VARIANT PLANT STEPS [--seq]\n");
    return 2;
  }
  const std::string lane = argv[1];
  const bool folded = std::string(argv[2]) == "folded";
  const Variant v = parse_variant(argv[3]);
  const PlantSetting ps = parse_plant(argv[4]);
  const long steps = std::atol(argv[5]);
  const bool seq = argc > 6 && std::string(argv[6]) == "--seq";
  int fds[2];
  if (pipe(fds) != 0) return 3;
  const pid_t pid = fork();
  if (pid == 0) {
    if (lane == "f64x1") child<F64x1>(folded, v, ps, steps, fds[1]);
    if (lane == "f64x8") child<F64x8>(folded, v, ps, steps, fds[1]);
    if (lane == "f64x16") child<F64x16>(folded, v, ps, steps, fds[1]);
    if (lane == "f32x16") child<F32x16>(folded, v, ps, steps, fds[1]);
    if (lane == "f32x32") child<F32x32>(folded, v, ps, steps, fds[1]);
    _exit(4);
  }
  std::uintptr_t fn = 0;
  if (read(fds[0], &fn, sizeof fn) != sizeof fn) return 5;
  int status = 0;
  waitpid(pid, &status, 0);  // the first SIGSTOP
  if (!WIFSTOPPED(status)) return 6;
  std::map<long, long> hist;
  std::vector<long> order;
  long total = 0;
  for (;;) {
    if (ptrace(PTRACE_SINGLESTEP, pid, nullptr, nullptr) != 0) return 7;
    waitpid(pid, &status, 0);
    if (!WIFSTOPPED(status)) return 8;
    if (WSTOPSIG(status) != SIGTRAP) break;  // the second SIGSTOP: the loop has returned
    user_regs_struct regs;
    ptrace(PTRACE_GETREGS, pid, nullptr, &regs);
    const long off = long(regs.rip) - long(fn);
    ++hist[off];
    if (seq) order.push_back(off);
    ++total;
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  std::printf("fn imr_%s_%s_%s total %ld\n", folded ? "folded" : "loop", lane.c_str(),
              folded ? "afo" : (v == Variant::nafo ? "nafo" : "afo"), total);
  if (seq)
    for (long o : order) std::printf("%ld\n", o);
  else
    for (const auto& [o, c] : hist) std::printf("%ld %ld\n", o, c);
}
