// The vocabulary of the linearization, with the names studies and the CSV
// files use: the classes of a cell and the parameters a sweep moves. Light
// on purpose: the renderers read these names from CSVs without the kernels.
#pragma once

#include <string>

namespace imr {

enum class LinearClass {
  stable,          // max_real < -tol
  marginal,        // |max_real| <= tol
  unstable,        // max_real > tol
  no_equilibrium,  // Newton found no fixed point (or a non-finite one)
  discontinuity,   // the equilibrium sits on a sign rule's switching surface
  out_of_range,    // the operating point is beyond the torque or voltage limit
};
inline constexpr int kLinearClassCount = 6;
inline constexpr const char* kLinearClassNames[kLinearClassCount] = {"stable",        "marginal",
                                                                     "unstable",      "no_equilibrium",
                                                                     "discontinuity", "out_of_range"};
inline const char* linear_class_name(LinearClass c) { return kLinearClassNames[int(c)]; }

// One parameter of a sweep. Machine ratios act on the drive's model (the
// plant stays nominal): Rs, Rr scale the resistances; Lm scales the
// magnetizing inductance with the leakages kept; Lsigma scales both leakages.
enum class SweepParam { speed, torque, k_c, c_alpha, c_psi, gamma, gamma1, filter_bw, Rs_ratio, Rr_ratio, Lm_ratio,
                        Lsigma_ratio };
inline constexpr int kSweepParamCount = 12;
inline constexpr const char* kSweepParamNames[kSweepParamCount] = {
    "speed", "torque", "k_c", "c_alpha", "c_psi", "gamma", "gamma1", "filter_bw",
    "Rs_ratio", "Rr_ratio", "Lm_ratio", "Lsigma_ratio"};
inline bool is_model_ratio(SweepParam p) { return int(p) >= int(SweepParam::Rs_ratio); }
// The observer key a gain's sweep moves ("filter_bw": the bandwidth in
// force), or nullptr for the operating point and the model ratios.
inline const char* sweep_observer_key(SweepParam p) {
  switch (p) {
    case SweepParam::k_c: return "k_c";
    case SweepParam::c_alpha: return "c_alpha";
    case SweepParam::c_psi: return "c_psi";
    case SweepParam::gamma: return "gamma";
    case SweepParam::gamma1: return "gamma1";
    case SweepParam::filter_bw: return "filter_bandwidth";
    default: return nullptr;
  }
}
// The parameter of a name, or -1.
inline int sweep_param_index(const std::string& name) {
  for (int k = 0; k < kSweepParamCount; ++k)
    if (name == kSweepParamNames[k]) return k;
  return -1;
}

}  // namespace imr
