// [[sweep]]: an observer key as a study axis (issue 20). The expansion as
// the loader reads it (labels, values, several keys, products, the errors
// with file, line and key), and a run of a sweep against the same observers
// written out by hand: the same drives, byte for byte.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "cli_support.h"
#include "engine/study.h"
#include "kernels/observers.h"
#include "test_studies.h"

namespace imr::engine {
namespace {

namespace fs = std::filesystem;

Study from_text(const std::string& text) { return load_study("sweep.toml", {}, text); }

// A key's value in an observer, by name.
double key_of(const ObserverChoice& o, const char* key) {
  double v = 0;
  EXPECT_TRUE(observer_key_value(o.observer, o.keys, key, v)) << key;
  return v;
}

std::vector<std::string> labels_of(const Study& st) {
  std::vector<std::string> v;
  for (const ObserverChoice& o : st.observers) v.push_back(o.label);
  return v;
}

// The issues of a study that must fail.
std::vector<StudyIssue> issues_of(const std::string& text) {
  try {
    from_text(text);
  } catch (const StudyError& e) {
    return e.issues;
  }
  ADD_FAILURE() << "the study loaded:\n" << text;
  return {};
}

const std::string kTwo = std::string(test::kRobustAfo) + "[[observers]]\nlabel = \"nafo\"\nkind = \"nafo\"\n";

TEST(Sweep, ReplacesTheObserverInPlaceByOnePerValue) {
  const Study st = from_text(kTwo + "[[sweep]]\nobserver = \"afo_robust\"\nkey = \"k_c\"\nvalues = [2, 4.5, 8]\n");
  EXPECT_EQ(labels_of(st), (std::vector<std::string>{"afo_robust_k_c=2", "afo_robust_k_c=4.5", "afo_robust_k_c=8", "nafo"}));
  EXPECT_EQ(key_of(st.observers[0], "k_c"), 2);
  EXPECT_EQ(key_of(st.observers[1], "k_c"), 4.5);
  EXPECT_EQ(key_of(st.observers[2], "k_c"), 8);
  // The entry's other keys stay: k_f sign_hat as written, not the default.
  const Study plain = from_text(kTwo);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(key_of(st.observers[k], "k_f"), key_of(plain.observers[0], "k_f"));
  EXPECT_EQ(st.observers[3].observer, plain.observers[1].observer);
  // The manifest's study lists the expanded observers with what was swept.
  ASSERT_EQ(st.resolved["observers"].size(), 4u);
  EXPECT_EQ(st.resolved["observers"][1]["label"], "afo_robust_k_c=4.5");
  EXPECT_EQ(st.resolved["observers"][1]["k_c"], 4.5);
  EXPECT_EQ(st.resolved["observers"][1]["swept"], "k_c = 4.5");
  EXPECT_FALSE(st.resolved["observers"][3].contains("swept"));
}

TEST(Sweep, RangesSeveralKeysProductsAndLabels) {
  // { from, to, steps }, inclusive; the study's only observer needs no name.
  const Study range = from_text(std::string(test::kRobustAfo) + "[sweep]\nkey = \"k_c\"\nvalues = { from = 2, to = 6, steps = 3 }\n");
  EXPECT_EQ(labels_of(range), (std::vector<std::string>{"afo_robust_k_c=2", "afo_robust_k_c=4", "afo_robust_k_c=6"}));
  // Two keys moved together, as tuples and as a range of tuples.
  const Study tuples = from_text(std::string(test::kRobustAfo) +
                                 "[sweep]\nkey = [\"k_c\", \"c_alpha\"]\nvalues = [[2, 0.5], [4, 1.5]]\n");
  EXPECT_EQ(labels_of(tuples), (std::vector<std::string>{"afo_robust_k_c=2_c_alpha=0.5", "afo_robust_k_c=4_c_alpha=1.5"}));
  EXPECT_EQ(key_of(tuples.observers[1], "c_alpha"), 1.5);
  const Study both = from_text(std::string(test::kRobustAfo) +
                               "[sweep]\nkey = [\"k_c\", \"c_alpha\"]\nvalues = { from = [2, 0.5], to = [4, 1.5], steps = 3 }\n");
  EXPECT_EQ(key_of(both.observers[1], "k_c"), 3);
  EXPECT_EQ(key_of(both.observers[1], "c_alpha"), 1);
  // Two sweeps of one observer: their product, the first one outer; given
  // labels name the observer and the second sweep appends its own.
  const Study product = from_text(std::string(test::kRobustAfo) +
                                  "[[sweep]]\nkey = \"k_c\"\nvalues = [2, 4]\nlabels = [\"soft\", \"hard\"]\n"
                                  "[[sweep]]\nkey = \"c_alpha\"\nvalues = [0.5, 1]\n");
  EXPECT_EQ(labels_of(product), (std::vector<std::string>{"soft_c_alpha=0.5", "soft_c_alpha=1", "hard_c_alpha=0.5",
                                                          "hard_c_alpha=1"}));
  EXPECT_EQ(key_of(product.observers[2], "k_c"), 4);
  EXPECT_EQ(key_of(product.observers[2], "c_alpha"), 0.5);
  // A choice key by name.
  const Study choice = from_text(std::string(test::kRobustAfo) + "[sweep]\nkey = \"k_f\"\nvalues = [\"const\", \"sign_hat\"]\n");
  EXPECT_EQ(labels_of(choice), (std::vector<std::string>{"afo_robust_k_f=const", "afo_robust_k_f=sign_hat"}));
  EXPECT_NE(key_of(choice.observers[0], "k_f"), key_of(choice.observers[1], "k_f"));
}

TEST(Sweep, BadSweepsNameTheirLineAndKey) {
  struct Case {
    std::string sweep;
    int line;  // within the sweep's text, from 1
    std::string key, reason;
  };
  const Case cases[] = {
      // Each value is read as the observer's key: its range applies, blamed on the value.
      {"key = \"k_c\"\nvalues = [2,\n  -1]\n", 3, "sweep[0].values[1]", "(got -1)"},
      {"key = \"k_c\"\nvalues = { from = -2, to = 2, steps = 3 }\n", 2, "sweep[0].values", "(got -2)"},
      {"key = \"k_c\"\nvalues = [\"big\"]\n", 2, "sweep[0].values[0]", "expected a number, got a string"},
      {"key = \"kc\"\nvalues = [2]\n", 1, "sweep[0].key", "'kc' is not a key of observer 'afo_robust' (kind \"afo\"; its keys: "},
      {"values = [2]\n", 0, "sweep[0].key", "missing: a sweep needs key"},
      {"key = \"k_c\"\n", 0, "sweep[0].values", "missing: a sweep needs values"},
      {"key = [\"k_c\", \"c_alpha\"]\nvalues = [[2, 0.5], [4]]\n", 2, "sweep[0].values[1]",
       "expected a list of 2 values (one per key), got a list of 1"},
      {"key = \"k_c\"\nvalues = [2, 4]\nlabels = [\"a\"]\n", 3, "sweep[0].labels", "expected a list of 2 labels"},
      {"key = \"k_c\"\nvalues = [2, 4]\nlabels = [\"a b\", \"c\"]\n", 3, "sweep[0].labels[0]", "without spaces"},
      {"key = \"k_c\"\nvalues = [2, 4]\nlabels = [\"a\", \"a\"]\n", 0, "sweep", "two observers are labelled 'a'"},
      {"key = \"k_c\"\nvalues = []\n", 2, "sweep[0].values", "empty list of values"},
      {"key = \"k_c\"\nvalues = [2]\nstep = 1\n", 3, "sweep[0].step", "unknown key"},
  };
  const std::string head = std::string(test::kRobustAfo) + "[[sweep]]\n";
  const int first = int(std::count(head.begin(), head.end(), '\n')) + 1;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.sweep);
    const std::vector<StudyIssue> issues = issues_of(head + c.sweep);
    ASSERT_EQ(issues.size(), 1u) << (issues.size() > 1 ? issues[1].text() : "");
    EXPECT_EQ(issues[0].key, c.key) << issues[0].text();
    EXPECT_NE(issues[0].reason.find(c.reason), std::string::npos) << issues[0].text();
    EXPECT_EQ(issues[0].source, "sweep.toml");
    if (c.line > 0) {
      EXPECT_EQ(issues[0].line, first + c.line - 1) << issues[0].text();
    }
  }
  // With several observers the sweep names its own, by a label that exists.
  EXPECT_NE(issues_of(kTwo + "[sweep]\nkey = \"k_c\"\nvalues = [2]\n").at(0).reason.find("name the one to sweep"),
            std::string::npos);
  EXPECT_NE(issues_of(kTwo + "[sweep]\nobserver = \"afo\"\nkey = \"k_c\"\nvalues = [2]\n")
                .at(0)
                .reason.find("no observer labelled 'afo' (labels: afo_robust, nafo)"),
            std::string::npos);
  // One key of one observer is swept once.
  EXPECT_NE(issues_of(std::string(test::kRobustAfo) + "[[sweep]]\nkey = \"k_c\"\nvalues = [2]\n"
                                                      "[[sweep]]\nkey = \"k_c\"\nvalues = [4]\n")
                .at(0)
                .reason.find("is swept by an earlier [[sweep]] too"),
            std::string::npos);
}

// --set reaches a [[sweep]] entry by its index, as observers[K] reaches an
// observer; a label or an index beyond the list is refused by name.
TEST(Sweep, OverridesAddressAnEntryByIndex) {
  const std::string text = std::string(test::kRobustAfo) + "[[sweep]]\nkey = \"k_c\"\nvalues = [2, 4]\n";
  const Study st = load_study("sweep.toml", {"sweep[0].values=[1, 3, 5]"}, text);
  EXPECT_EQ(labels_of(st), (std::vector<std::string>{"afo_robust_k_c=1", "afo_robust_k_c=3", "afo_robust_k_c=5"}));
  const auto refused = [&](const std::string& set) {
    try {
      load_study("sweep.toml", {set}, text);
    } catch (const StudyError& e) {
      return e.issues.at(0).reason;
    }
    return std::string("loaded");
  };
  EXPECT_EQ(refused("sweep[1].values=[1]"), "no sweep[1]: the study has 1 entries, numbered from 0");
  EXPECT_EQ(refused("sweep[afo_robust].values=[1]"), "a [[sweep]] entry is named by its index: sweep[K].key, K from 0");
  EXPECT_EQ(refused("sweep[0]=1"), "expected sweep[K].key");
}

// The swept observers are the observers written out: the same map rows,
// instances and observers.csv, byte for byte.
TEST(Sweep, RunsTheSameDrivesAsTheObserversWrittenOut) {
  const fs::path dir = test::scratch_dir();
  const std::string grid = "[grid]\nspeed = [0.0, 0.05]\ntorque = [-0.55, 0.5]\n[mc]\nsamples = 6\nseed = 4\n"
                           "[run]\nduration = 0.6\n[uncertainty]\nRs = { uniform = 0.1 }\n";
  std::string by_hand = grid;
  for (const char* kc : {"2", "6"})
    by_hand += std::string("[[observers]]\nlabel = \"afo_robust_k_c=") + kc + "\"\nkind = \"afo\"\nk_c = " + kc +
               "\nk_f = \"sign_hat\"\nfilter = \"s_omega\"\n";
  test::write_file(dir / "hand.toml", by_hand);
  test::write_file(dir / "sweep.toml", grid + test::kRobustAfo + "[sweep]\nkey = \"k_c\"\nvalues = [2, 6]\n");
  for (const char* s : {"hand", "sweep"}) {
    const auto r = test::run_imrobust({"run", (dir / (std::string(s) + ".toml")).string(), "--out",
                                       (dir / s).string(), "--quiet", "--no-render"});
    ASSERT_EQ(r.status, 0) << r.err;
  }
  for (const char* f : {"map.csv", "instances.csv", "observers.csv", "samples.csv"})
    EXPECT_EQ(test::read_file(dir / "hand" / f), test::read_file(dir / "sweep" / f)) << f;
}

}  // namespace
}  // namespace imr::engine
