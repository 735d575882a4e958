// Folded configs (kernels/folded.h): the default drive and the default
// study's observers run with their choices as compile-time constants; the
// results must be those of the generic step bit for bit, and with_folded
// must pick the folded code exactly when the block's choices match.
#include <gtest/gtest.h>

#include <cstring>
#include <type_traits>
#include <vector>

#include "kernels/folded.h"
#include "kernels/instance.h"
#include "kernels/observers.h"
#include "tests/kernels/paper_keys.h"

namespace imr {
namespace {

// The default study's three observers, over operating points that converge,
// bias and diverge (so frozen lanes are compared too).
std::vector<InstanceSpec> population(int which) {
  std::vector<InstanceSpec> out;
  int n = 0;
  for (double torque : {-0.75, 0.5})
    for (double omega : {0.03, 0.05, -0.05, 0.0, 0.1, 0.3, -0.3, 0.02}) {
      InstanceSpec s = paper_instance();
      if (which == 2) testing::set_kind(s, ObserverKind::nafo);
      if (which == 2) testing::key(s, "gamma") = 1.0;
      if (which > 0) {
        testing::key(s, "k_c") = 6.0;
        testing::set_kf(s, KfMode::sign_hat);
        testing::set_filter(s, which == 1 ? FilterPlace::s_omega : FilterPlace::speed);
        testing::key(s, "filter_bandwidth_value") = which == 1 ? 0.0543 : 0.01;
      }
      s.model_machine.Rs *= 1.0 + 0.2 * double(n % 3 - 1);
      s.model_machine.Rr *= 1.0 - 0.2 * double(n % 2);
      start_at_operating_point(s, omega, torque, 0.02, 0.02);
      prepare(s, DriveConfig{}.Ts);
      out.push_back(s);
      ++n;
    }
  return out;
}

// The states and metrics bit for bit (lanes of doubles or floats, no
// padding); the masks lane by lane (their storage is the ISA's).
template <class B>
bool same_bits(const B& a, const B& b) {
  bool same = std::memcmp(&a.x, &b.x, sizeof a.x) == 0 && std::memcmp(&a.m, &b.m, sizeof a.m) == 0;
  for (int l = 0; l < int(a.active.size()); ++l) same = same && bool(a.active[l]) == bool(b.active[l]);
  return same;
}

template <class L, class O>
void expect_folded_equals_generic(const std::vector<InstanceSpec>& specs, const char* what, bool must_diverge) {
  DriveConfig cfg;
  const long steps = 10000;
  set_window(cfg, steps, 0.5);
  BlockFor<L, O> generic = make_block<L, O>(specs), folded = generic;
  bool was_folded = false;
  NoTrace sink;
  run_block_t<L, O, NoTrace>(generic, cfg, generic.opt, 0, steps, sink);
  with_folded<O>(cfg, folded.opt, [&](const auto& c, const auto& o) {
    was_folded = !std::is_same_v<std::remove_cvref_t<decltype(c)>, DriveConfig>;
    run_block_t<L, O, NoTrace>(folded, c, o, 0, steps, sink);
  });
  EXPECT_TRUE(was_folded) << what << ": the default drive and this observer are folded";
  EXPECT_TRUE(same_bits(generic, folded)) << what << ": folded and generic steps differ";
  if (must_diverge) {
    EXPECT_FALSE(all_of(generic.active)) << what << ": frozen lanes are compared too";
  }
}

TEST(Folded, DefaultStudysObserversGiveTheGenericStepsBits) {
  const char* names[] = {"classical AFO", "robust AFO", "NAFO"};
  for (int which = 0; which < 3; ++which) {
    const std::vector<InstanceSpec> specs = population(which);
    if (which == 2) {
      expect_folded_equals_generic<Simd<double, 8>, FullOrderNafo>(specs, names[which], false);
      expect_folded_equals_generic<Simd<float, 16>, FullOrderNafo>(specs, names[which], false);
    } else {
      expect_folded_equals_generic<Simd<double, 8>, FullOrderAfo>(specs, names[which], which == 0);
      expect_folded_equals_generic<Simd<float, 16>, FullOrderAfo>(specs, names[which], which == 0);
    }
  }
}

// Anything else runs the generic step: another plant, noise, speed mode, or
// options no folded set has.
TEST(Folded, OtherChoicesRunTheGenericStep) {
  const auto folded = [](const DriveConfig& cfg, const FullOrderOptions& opt) {
    bool f = false;
    with_folded<FullOrderAfo>(cfg, opt, [&](const auto& c, const auto& o) {
      f = !std::is_same_v<std::remove_cvref_t<decltype(c)>, DriveConfig> &&
          !std::is_same_v<std::remove_cvref_t<decltype(o)>, FullOrderOptions>;
    });
    return f;
  };
  const FullOrderOptions def{};
  EXPECT_TRUE(folded(DriveConfig{}, def));
  DriveConfig c = DriveConfig{};
  c.plant = PlantMethod::exact_hold;  // what by_mode runs here: the same step
  EXPECT_TRUE(folded(c, def));
  c.hold_terms = 6;
  EXPECT_FALSE(folded(c, def));
  c = DriveConfig{};
  c.plant = PlantMethod::rk4;
  EXPECT_FALSE(folded(c, def));
  c = DriveConfig{};
  c.noise = true;
  EXPECT_FALSE(folded(c, def));
  c = DriveConfig{};
  c.mode = ControlMode::speed;
  EXPECT_FALSE(folded(c, def));
  c = DriveConfig{};
  c.observer_current = ObserverCurrent::held;
  EXPECT_FALSE(folded(c, def));
  FullOrderOptions o{};
  o.method = ObserverMethod::euler;
  EXPECT_FALSE(folded(DriveConfig{}, o));
  o = FullOrderOptions{};
  o.kf = KfMode::sign_hat;
  EXPECT_FALSE(folded(DriveConfig{}, o));  // sign_hat without the s_omega filter
  o.filter = FilterPlace::s_omega;
  EXPECT_TRUE(folded(DriveConfig{}, o));
}

}  // namespace
}  // namespace imr
