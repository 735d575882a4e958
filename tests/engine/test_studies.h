// Study texts shared by several engine tests.
#pragma once

#include <string>

namespace imr::test {

// The classical AFO and the NAFO of the paper.
inline const char* const kTwoObservers = R"(
[[observers]]
label = "classical"
k_c = 0.0
[[observers]]
label = "nafo"
kind = "nafo"
k_c = 6.0
filter = "s_omega"
)";

// The default study's robust AFO (k_c = 6, k_f = sgn(omega^), Remark 4 on s_omega).
inline const char* const kRobustAfo = R"(
[[observers]]
label = "afo_robust"
kind = "afo"
k_c = 6.0
k_f = "sign_hat"
filter = "s_omega"
)";

// Small but not trivial: two observers, 3 x 2 cells, 5 samples (so blocks
// are partly filled and span cells), parameter errors and sensor noise.
inline std::string small_study() {
  return std::string(R"(
[study]
name = "determinism"
[grid]
speed = [-0.05, 0.05, 0.3]
torque = [-0.75, 0.5]
[mc]
samples = 5
seed = 7
[uncertainty]
Rs = { uniform = 0.3 }
Rr = { normal = 0.1, truncate = 2.0 }
temperature = { uniform = 40.0 }
[sensors]
noise = 0.002
[run]
duration = 0.4
)") + kTwoObservers;
}

}  // namespace imr::test
