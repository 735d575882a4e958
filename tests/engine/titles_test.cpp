// Study names and observer labels are free text inside plots markup: an
// underscore must print as an underscore, not start a subscript.
#include <gtest/gtest.h>

#include "engine/manifest_facts.h"
#include "plots/text.h"

namespace {

using imrobust::plots::parse_markup;
using imrobust::plots::ScriptLevel;

std::u32string plain(const std::string& markup, bool& all_normal) {
  std::u32string out;
  all_normal = true;
  for (const auto& g : parse_markup(markup)) {
    out += g.codepoint;
    all_normal &= g.level == ScriptLevel::normal && !g.hat;
  }
  return out;
}

TEST(Titles, StudyNamesAndLabelsPrintLiterally) {
  for (const std::string s : {"deadtime_offset", "x^2 {a} \\b", "my_observer_2"}) {
    bool normal = false;
    const std::u32string got = plain(imr::engine::escaped_markup(s), normal);
    EXPECT_EQ(got, std::u32string(s.begin(), s.end())) << s;
    EXPECT_TRUE(normal) << s;
  }
  bool normal = false;
  EXPECT_EQ(plain(imr::engine::observer_title("my_obs"), normal), U"my_obs");
  EXPECT_EQ(imr::engine::observer_title("afo_robust"), "robust AFO");
  EXPECT_EQ(imr::engine::observer_title("afo_sangwongwanich"), "AFO, Sangwongwanich rec.");
  // Unescaped, the same name would have been set with a subscript.
  EXPECT_FALSE((plain("deadtime_offset", normal), normal));
}

// Another registered observer's panel is titled by its label alone: the
// paper's gamma is not one of its keys.
TEST(Titles, OtherObserversShowNoPaperGains) {
  EXPECT_EQ(imr::engine::manifest_detail::gains_text({{"kind", "reduced_order_rs"}, {"k_rs", 0.3}}), "");
  EXPECT_EQ(imr::engine::manifest_detail::gains_text({{"kind", "afo"}}), "\\gamma = 0.8");
  EXPECT_EQ(imr::engine::manifest_detail::gains_text({{"label", "nafo"}, {"kind", "nafo"}, {"gamma", 1.0}}), "\\gamma = 1");
}

// The filter key's values are identifiers: "s_omega" is s with a subscript
// omega in the title, not s with a subscript o followed by "mega".
TEST(Titles, FilterNamesPrintAsSymbols) {
  bool normal = true;
  const std::string s = imr::engine::manifest_detail::gains_text({{"kind", "afo"}, {"filter", "s_omega"}});
  EXPECT_EQ(plain(s, normal), U"\u03b3 = 0.8, filter s\u03c9") << s;
  const std::string w = imr::engine::manifest_detail::gains_text({{"kind", "nafo"}, {"filter", "speed"}});
  EXPECT_EQ(plain(w, normal), U"\u03b3 = 0.8, filter \u03c9") << w;
  EXPECT_EQ(imr::engine::manifest_detail::gains_text({{"kind", "afo"}, {"filter", "none"}}), "\\gamma = 0.8");
}

}  // namespace
