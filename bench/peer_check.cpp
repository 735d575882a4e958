// Agreement of the peers with the kernel on a short run of the population
// (400 samples: through the speed ramp and the torque step), for every
// plant of bench_plants() (the default and rk4x4).
//   peer_check                 kernel (double x16) vs the scalar C++ peer
//   peer_check --dump PREFIX   also writes PREFIX<variant>[_held]_<plant>.txt:
//                              every lane's parameters, initial and final
//                              state and metrics, for bench/numpy_peer.py
//                              --check; and PREFIXdesign_<design>_<plant>.txt
//                              at the default plant
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench/peer_from_spec.h"

using namespace imr;
using namespace imr::bench;

namespace {

long kSteps = 400;  // peer_check --dump PREFIX [STEPS]
constexpr int kInstances = 64;
using L = Simd<double, 16>;

std::vector<std::string> names_of(const char* prefix, std::initializer_list<const char*> fields) {
  std::vector<std::string> out;
  for (const char* f : fields) out.push_back(std::string(prefix) + f);
  return out;
}

// Column names of DriveParams<double>, DriveState<double>, MetricAccum<double>
// in declaration order (checked against their sizes).
std::vector<std::string> param_names() {
  std::vector<std::string> n;
  auto add = [&](std::vector<std::string> v) { n.insert(n.end(), v.begin(), v.end()); };
  for (const char* c : {"plant.", "model."}) add(names_of(c, {"a1", "a2", "a3", "a4", "a5", "a6", "lm_lr", "inv_J"}));
  add(names_of("gains.", {"gamma", "gamma1", "gamma_p", "c_alpha", "c_psi", "c_psi1", "k_c", "k_f_const", "filter_bw",
                          "filter_alpha", "hysteresis", "pole_factor", "lambda_s.a", "lambda_s.b",
                          "lambda_r.a", "lambda_r.b", "lambda0", "omega_lambda", "kappa"}));
  for (const char* c : {"speed.", "x12.", "flux.", "x22."}) add(names_of((std::string("control.") + c).c_str(), {"kp", "ki", "limit"}));
  add(names_of("control.", {"x21_ref", "u_max", "delay"}));
  add(names_of("inverter.", {"dead_voltage", "compensation", "threshold", "r_on", "i_linear", "dc_gain_error"}));
  add(names_of("sensors.", {"offset_a", "offset_b", "gain_a", "gain_b", "noise", "quantum"}));
  for (const char* prof : {"speed", "torque"})
    for (const char* f : {"t", "v", "inv_dt"})
      for (int k = 0; k < kKnots; ++k) n.push_back(std::string("prof.") + prof + "." + f + std::to_string(k));
  n.push_back("sensored");
  return n;
}
std::vector<std::string> state_names(const char* pre) {
  return names_of(pre, {"plant.i.a", "plant.i.b", "plant.psi.a", "plant.psi.b", "plant.omega", "ctrl.i_speed",
                        "ctrl.i_x12", "ctrl.i_flux", "ctrl.i_x22", "ctrl.u_prev.a", "ctrl.u_prev.b", "obs.i.a",
                        "obs.i.b", "obs.psi.a", "obs.psi.b", "obs.omega", "obs.s_filt", "obs.omega_filt", "obs.k_f"});
}
std::vector<std::string> metric_names() {
  return names_of("m.", {"n1", "n2", "err_sq1", "err_sq2", "speed_err_sum", "speed_err_min", "speed_err_max",
                         "torque_err_sum", "flux_cross_sum", "flux_dot_sum", "psi_sq_sum", "psi_hat_sq_sum", "te_sum",
                         "te_sq_sum", "limit_steps",
                         "diverged_at"});
}

template <class S>
void append(std::vector<double>& row, const S& s) {
  for_each_leaf([&](const double& x) { row.push_back(x); }, s);
}

double rel(double a, double b) { return std::fabs(a - b) / std::max(1.0, std::fabs(b)); }

// The instances through the kernel, double x16, kSteps samples.
std::vector<Block<L>> run_kernel(Variant v, const std::vector<InstanceSpec>& specs, const DriveConfig& cfg) {
  std::vector<Block<L>> blocks;
  for (std::size_t b = 0; b < specs.size() / 16; ++b) {
    blocks.push_back(make_block<L>(std::vector<InstanceSpec>(specs.begin() + long(16 * b), specs.begin() + long(16 * b + 16))));
    run_variant(v, blocks.back(), cfg, 0, kSteps);
  }
  return blocks;
}

// PREFIX<name>.txt for bench/numpy_peer.py --check: the kernel's result of
// every instance beside its parameters and initial state.
bool write_dump(const std::string& path, const char* variant, const char* gain, bool pi_law, const DriveConfig& cfg,
                const PlantSetting& ps, const std::vector<InstanceSpec>& specs, const std::vector<Block<L>>& blocks,
                bool interpolated) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return false;
  std::vector<std::string> names = param_names(), s0 = state_names("x0."), s1 = state_names("x1."), mn = metric_names();
  static_assert(sizeof(DriveState<double>) == 19 * sizeof(double));
  static_assert(sizeof(MetricAccum<double>) == 16 * sizeof(double));
  if (names.size() * sizeof(double) != sizeof(DriveParams<double>)) {
    std::fprintf(stderr, "peer_check: param_names() names %zu doubles, DriveParams<double> has %zu: "
                 "a field was added to the parameters without its name here\n",
                 names.size(), sizeof(DriveParams<double>) / sizeof(double));
    std::exit(3);
  }
  names.insert(names.end(), s0.begin(), s0.end());
  names.insert(names.end(), s1.begin(), s1.end());
  names.insert(names.end(), mn.begin(), mn.end());
  names.push_back("active");
  std::fprintf(f, "# variant=%s gain=%s pi_law=%d steps=%ld Ts=%.17g current=%s plant=%s\n", variant, gain,
               int(pi_law), kSteps, cfg.Ts, interpolated ? "interpolated" : "held", ps.name().c_str());
  for (std::size_t c = 0; c < names.size(); ++c) std::fprintf(f, "%s%s", c ? " " : "", names[c].c_str());
  std::fprintf(f, "\n");
  for (std::size_t n = 0; n < specs.size(); ++n) {
    const Block<double> one = make_block<double>({specs[n]});
    std::vector<double> row;
    append(row, one.p);
    append(row, one.x);
    const Block<L>& b = blocks[n / 16];
    append(row, get_lane(b.x, int(n % 16)));
    append(row, get_lane(b.m, int(n % 16)));
    row.push_back(lane_get(b.active, int(n % 16)) ? 1.0 : 0.0);
    for (std::size_t c = 0; c < row.size(); ++c) std::fprintf(f, "%s%.17g", c ? " " : "", row[c]);
    std::fprintf(f, "\n");
  }
  std::fclose(f);
  return true;
}

// The literature's gain designs (kernels/README.md, "Gain designs") and
// Kubota's PI speed law, for the numpy peer only (the scalar C++ peer has
// the paper's gains): half the instances motoring, half regenerating, at
// speeds 0.15..0.65 p.u. and |T| 0.2..0.7, the model 5 % off in Rs.
struct Design {
  const char* name;  // the dump's
  const char* gain;  // the study key's value
  GainDesign design;
  double gamma_p;
};
constexpr Design kDesigns[] = {{"zero", "zero", GainDesign::zero, 0},
                               {"kubota_pi", "kubota", GainDesign::kubota, 0.5},
                               {"inverse_gamma", "inverse_gamma", GainDesign::inverse_gamma, 0},
                               {"hinkkanen_luomi", "hinkkanen_luomi", GainDesign::hinkkanen_luomi, 0},
                               {"sangwongwanich", "sangwongwanich", GainDesign::sangwongwanich, 0}};

InstanceSpec design_instance(const Design& d, int n, double Ts) {
  InstanceSpec s = paper_instance();
  const int a = n % 8, b = (n * 5 + 1) % 8;
  const double omega = 0.15 + 0.5 * a / 7.0, torque = (n % 2 ? -1 : 1) * (0.2 + 0.5 * b / 7.0);
  s.model_machine.Rs *= 1.05;
  s.p.control = paper_control(s.model_machine);
  start_at_operating_point(s, omega, torque, 0.01, 0.01);
  s.speed = {{0, omega}, {6, omega}, {9, omega + 0.05}};
  s.torque = {{0, torque}};
  s.observer_keys[fo_key::gain] = double(d.design);
  s.observer_keys[fo_key::gamma_p] = d.gamma_p;
  s.observer_keys[fo_key::lambda_s] = -0.5;  // studies/baselines.toml's inverse-Gamma example
  s.observer_keys[fo_key::lambda_s_im] = 1.0;
  s.observer_keys[fo_key::lambda_r] = -1.0;
  s.observer_keys[fo_key::lambda_r_im] = 0.0;
  prepare(s, Ts);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const char* dump = argc >= 3 && std::strcmp(argv[1], "--dump") == 0 ? argv[2] : nullptr;
  if (dump && argc >= 4) kSteps = std::atol(argv[3]);
  int failures = 0;
  // Both plants and both observer current inputs the peers implement: the
  // default (interpolated) and i[k] held.
  for (const PlantSetting& ps : bench_plants())
  for (Variant v : kVariants)
  for (const bool interpolated : {true, false}) {
    DriveConfig cfg = variant_config(v, ps);
    cfg.observer_current = interpolated ? ObserverCurrent::interpolated : ObserverCurrent::held;
    const std::string name = std::string(variant_name(v)) + (interpolated ? "" : "_held");
    std::vector<InstanceSpec> specs;
    for (int n = 0; n < kInstances; ++n) specs.push_back(population_instance(v, n, cfg.Ts));

    // The kernel, double x16.
    const std::vector<Block<L>> blocks = run_kernel(v, specs, cfg);
    // The scalar peer.
    double worst_state = 0, worst_metric = 0;
    int inactive = 0;
    for (int n = 0; n < kInstances; ++n) {
      const peer::Params p = to_peer(specs[n], v);
      peer::State s = to_peer_state(specs[n]);
      for (long k = 0; k < kSteps; ++k) peer::step(p, s, k, cfg.Ts, to_peer(ps), interpolated);
      const Block<L>& b = blocks[n / 16];
      const int l = n % 16;
      const DriveState<double> x = get_lane(b.x, l);
      const MetricAccum<double> m = get_lane(b.m, l);
      inactive += !lane_get(b.active, l) + !s.active;
      const double st[][2] = {{s.i.a, x.plant.i.a}, {s.i.b, x.plant.i.b}, {s.psi.a, x.plant.psi.a},
                              {s.psi.b, x.plant.psi.b}, {s.ih.a, x.obs.i.a}, {s.ih.b, x.obs.i.b},
                              {s.psih.a, x.obs.psi.a}, {s.psih.b, x.obs.psi.b}, {s.omega_hat, x.obs.omega},
                              {s.i_x12, x.ctrl.i_x12}, {s.i_flux, x.ctrl.i_flux}, {s.i_x22, x.ctrl.i_x22},
                              {s.u_prev.a, x.ctrl.u_prev.a}, {s.u_prev.b, x.ctrl.u_prev.b}};
      for (const auto& q : st) worst_state = std::max(worst_state, rel(q[0], q[1]));
      const double n_k = m.n1 + m.n2;
      const double mt[][2] = {{double(s.n), n_k}, {s.err_sq, m.err_sq1 + m.err_sq2}, {s.speed_err_sum, m.speed_err_sum},
                              {s.speed_err_min, m.speed_err_min}, {s.speed_err_max, m.speed_err_max},
                              {s.torque_err_sum, m.torque_err_sum}, {s.flux_cross_sum, m.flux_cross_sum},
                              {s.flux_dot_sum, m.flux_dot_sum}, {s.te_sum, m.te_sum}, {s.te_sq_sum, m.te_sq_sum},
                              {double(s.limit_steps), m.limit_steps}};
      for (const auto& q : mt) worst_metric = std::max(worst_metric, rel(q[0], q[1]));
    }
    const bool ok = worst_state <= 1e-11 && worst_metric <= 1e-11 && inactive == 0;
    failures += !ok;
    std::printf("peer_check scalar_cpp %s plant=%s instances=%d steps=%ld max_rel_state=%.2e max_rel_metric=%.2e "
                "inactive=%d %s\n",
                name.c_str(), ps.name().c_str(), kInstances, kSteps, worst_state, worst_metric, inactive,
                ok ? "OK" : "FAIL");

    if (dump && !write_dump(std::string(dump) + name + "_" + ps.name() + ".txt", variant_name(v), "paper", false, cfg,
                            ps, specs, blocks, interpolated))
      return 2;
  }
  // The gain designs change the observer only: the default plant is enough.
  if (dump)
    for (const Design& d : kDesigns) {
      const PlantSetting ps{};
      const DriveConfig cfg = variant_config(Variant::afo, ps);
      std::vector<InstanceSpec> specs;
      for (int n = 0; n < kInstances; ++n) specs.push_back(design_instance(d, n, cfg.Ts));
      const std::vector<Block<L>> blocks = run_kernel(Variant::afo, specs, cfg);
      if (!write_dump(std::string(dump) + "design_" + d.name + "_" + ps.name() + ".txt", "afo", d.gain,
                      d.gamma_p != 0, cfg, ps, specs, blocks, true))
        return 2;
    }
  return failures ? 1 : 0;
}
