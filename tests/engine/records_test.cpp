// Records prove themselves (issue 15, item 3): an edited, swapped or cut
// record of DIR/cells.jsonl was copied into map.csv, observers.csv or,
// through merge, instances.csv with exit 0, or ended in a raw
// vector::_M_range_check. Every such line is now refused with its file and
// line (exit 2, nothing rewritten), whether its checksum was left as it was
// (an accident) or recomputed (the rows are checked against the study too),
// and --resume --drop-damaged computes the damaged cells again.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_support.h"
#include "engine/record_lines.h"
#include "test_studies.h"

namespace {

namespace fs = std::filesystem;
using imr::test::read_file;
using imr::test::run_imrobust;
using imr::test::write_file;
using nlohmann::json;

std::vector<std::string> run_args(const fs::path& study, const fs::path& out, std::vector<std::string> extra = {}) {
  std::vector<std::string> a = {"run", study.string(), "--out", out.string(), "--quiet", "--no-render"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> v;
  for (std::size_t at = 0; at < text.size();) {
    const std::size_t end = text.find('\n', at);
    v.push_back(text.substr(at, end - at));
    at = end + 1;
  }
  return v;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const std::string& l : lines) s += l + "\n";
  return s;
}

// Line `k` of a records file (1 = the header) edited as JSON and sealed
// again, as a careful forger would.
void reseal_line(const fs::path& file, std::size_t k, const std::function<void(json&)>& edit) {
  std::vector<std::string> lines = lines_of(read_file(file));
  json j = json::parse(imr::engine::unsealed_json(lines.at(k - 1)));
  j.erase("crc32");
  edit(j);
  std::string line = imr::engine::sealed_line(j.dump());
  line.pop_back();
  lines.at(k - 1) = line;
  write_file(file, joined(lines));
}

// One field of a CSV row (with its newline) replaced.
std::string with_field(const std::string& row, std::size_t field, const std::string& value) {
  std::vector<std::string> f;
  std::string cell;
  for (char c : row.substr(0, row.size() - 1)) {
    if (c == ',') f.push_back(cell), cell.clear();
    else cell += c;
  }
  f.push_back(cell);
  f.at(field) = value;
  std::string s;
  for (std::size_t i = 0; i < f.size(); ++i) s += (i ? "," : "") + f[i];
  return s + "\n";
}

std::string flipped_first(std::string flags) {
  flags.at(0) = flags.at(0) == '1' ? '0' : '1';
  return flags;
}

struct Records : ::testing::Test {
  fs::path dir = imr::test::scratch_dir();
  fs::path study = dir / "study.toml";
  fs::path ref = dir / "ref";
  void SetUp() override {
    write_file(study, imr::test::small_study());
    const auto r = run_imrobust(run_args(study, ref));
    ASSERT_EQ(r.status, 0) << r.err;
  }
  // A copy of the finished reference run, its records damaged by `damage`.
  fs::path damaged(const std::string& name, const std::function<void(const fs::path&)>& damage) {
    const fs::path out = dir / name;
    fs::copy(ref, out);
    damage(out / "cells.jsonl");
    return out;
  }
  // Every command that reads the records refuses them, naming the line and
  // the reason, and leaves the files as they were.
  void expect_refused(const fs::path& out, const std::string& where, const std::string& why) {
    const std::string map = read_file(out / "map.csv");
    for (const std::vector<std::string>& extra : {std::vector<std::string>{}, std::vector<std::string>{"--resume"}}) {
      const auto r = run_imrobust(run_args(study, out, extra));
      EXPECT_EQ(r.status, 2) << out.filename() << ": " << r.err;
      EXPECT_NE(r.err.find("cells.jsonl:" + where + ": damaged record"), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(why), std::string::npos) << r.err;
      EXPECT_NE(r.err.find("--drop-damaged"), std::string::npos) << r.err;
      EXPECT_EQ(read_file(out / "map.csv"), map);
    }
  }
};

TEST_F(Records, AnEditedLineFailsItsChecksum) {
  // unstable 0 -> 3 in the first map row, the checksum left as it was.
  const fs::path out = damaged("edited", [](const fs::path& f) {
    std::vector<std::string> lines = lines_of(read_file(f));
    std::string& l = lines.at(2);
    const std::size_t at = l.find("\"map\":[\"");
    const std::size_t unstable = l.find(',', l.find(',', l.find(',', at) + 1) + 1) + 1;  // the 4th field
    l.replace(unstable, 1, "3");
    write_file(f, joined(lines));
  });
  expect_refused(out, "3", "checksum mismatch");
}

TEST_F(Records, RowsThatDisagreeWithTheStudyAreRefusedEvenWhenResealed) {
  struct Case {
    const char* name;
    std::function<void(json&)> edit;
    std::string why;
  };
  const auto field = [](const json& j, std::size_t k) {
    const std::string row = j["map"][0].get<std::string>();
    std::size_t at = 0;
    for (std::size_t i = 0; i < k; ++i) at = row.find(',', at) + 1;
    return row.substr(at, row.find(',', at) - at);
  };
  const auto map_field = [](std::size_t k, std::string value) {
    return [=](json& j) { j["map"][0] = with_field(j["map"][0].get<std::string>(), k, value); };
  };
  // Line 3 is a record with another after it (a last line is taken as torn).
  const json line3 = json::parse(imr::engine::unsealed_json(lines_of(read_file(ref / "cells.jsonl")).at(2)));
  const int cell = line3["cell"].get<int>();
  const std::string unstable = field(line3, 3) == "3" ? "2" : "3";
  const Case cases[] = {
      {"unstable_edited", map_field(3, unstable), "p_unstable = " + field(line3, 4) + " for " + unstable + " of 5"},
      {"unstable_text", map_field(3, "many"), "unstable = 'many'"},
      {"unstable_beyond", map_field(3, "6"), "a count of 0 to 5"},
      {"number_text", map_field(5, "small"), "err_ss_mean = 'small' (not a number)"},
      {"extra_comma", [](json& j) { j["map"][1] = j["map"][1].get<std::string>().insert(3, ","); },
       "map row of 33 fields, not 32"},
      {"not_computed", map_field(30, "0"), "computed = '0'"},
      {"filled_from", map_field(31, "99"), "filled_from = '99'"},
      {"cell_index", [&](json& j) { j["cell"] = (cell + 3) % 6; },
       "map row of the point (" + field(line3, 0) + ", " + field(line3, 1) + "), cell " + std::to_string((cell + 3) % 6)},
      {"cell_beyond", [](json& j) { j["cell"] = 6; }, "no cell index of 0 to 5"},
      // Was printed as cell 18446744073709551615.
      {"cell_negative", [](json& j) { j["cell"] = -1; }, "no cell index of 0 to 5"},
      {"map_row_removed", [](json& j) { j["map"].erase(1); }, "not one map row per observer (2)"},
      {"instance_row_removed", [](json& j) { j["instances"].erase(7); },
       "not one instance row per observer and sample (10)"},
      {"instance_value", [](json& j) { j["instances"][2] = with_field(j["instances"][2].get<std::string>(), 8, "x"); },
       "instance row with a field 9 = 'x'"},
      {"instance_sample", [](json& j) { j["instances"][2] = with_field(j["instances"][2].get<std::string>(), 4, "3"); },
       "instance row of sample 3 where sample 2 belongs"},
      {"other_study", [](json& j) { j["study"] = "0123456789abcdef"; }, "not a record of this study"},
      {"flags_removed", [](json& j) { j.erase("unstable"); }, "not one string of unstable flags per observer (2)"},
      {"flag_flipped", [](json& j) { j["unstable"][0] = flipped_first(j["unstable"][0].get<std::string>()); },
       "that are not the map row's"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path out = damaged(c.name, [&](const fs::path& f) { reseal_line(f, 3, c.edit); });
    expect_refused(out, "3", c.why);
  }
}

// adaptive.sequential records: a row's samples are a round's end where its
// interval is decided (or all), and the instance rows are those samples'.
TEST(SequentialRecords, RowsThatStopWhereTheRuleDoesNotAreRefused) {
  const fs::path dir = imr::test::scratch_dir();
  const fs::path study = dir / "study.toml", ref = dir / "ref";
  write_file(study, "[study]\nname = \"seq\"\n[grid]\nspeed = [0.05, 0.1, 0.2]\ntorque = [-0.5, 0.5]\n[mc]\n"
                    "samples = 24\n[uncertainty]\nRs = { uniform = 0.2 }\n[run]\nduration = 0.3\n[adaptive]\n"
                    "sequential = true\n");
  ASSERT_EQ(run_imrobust(run_args(study, ref)).status, 0);
  // Line 3: a cell whose every sample converged, stopped after the first round of 6.
  const json line3 = json::parse(imr::engine::unsealed_json(lines_of(read_file(ref / "cells.jsonl")).at(2)));
  const std::string row = line3["map"][0].get<std::string>();
  ASSERT_NE(row.find(",6,0,0,"), std::string::npos) << row;  // speed,torque,6,0,0,...
  struct Case {
    const char* name;
    std::function<void(json&)> edit;
    std::string why;
  };
  const auto set_row = [](std::vector<std::pair<std::size_t, std::string>> fields) {
    return [=](json& j) {
      std::string r = j["map"][0].get<std::string>();
      for (const auto& [k, v] : fields) r = with_field(r, k, v);
      j["map"][0] = r;
    };
  };
  const Case cases[] = {
      // 7 is no round's end.
      {"not_a_round", set_row({{2, "7"}, {13, "7"}, {14, "0"}, {15, "0"}, {16, "0"}, {17, "0"}}), "adaptive.sequential uses a whole number of rounds of 6"},
      // 3 of 6 unstable holds 0.5: the rule goes on.
      {"undecided", set_row({{3, "3"}, {4, "0.5"}, {13, "3"}, {14, "0"}, {15, "3"}, {16, "0"}, {17, "0"}}), "stopped at 6 samples with 3 unstable"},
      {"row_beyond", [](json& j) { j["instances"][6] = j["instances"][5]; }, "instance row of sample 6 beyond the 6"},
      {"row_missing", [](json& j) { j["instances"][5] = ""; }, "instance row of sample 5 missing within the 6"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path out = dir / c.name;
    fs::copy(ref, out);
    reseal_line(out / "cells.jsonl", 3, c.edit);
    const auto r = run_imrobust(run_args(study, out, {"--resume"}));
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("cells.jsonl:3: damaged record"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.why), std::string::npos) << r.err;
  }
}

// The count kept, two samples' unstable flags exchanged: their instance rows
// disagree. The small study has two cells with both outcomes among the
// samples of one observer, so one of them is on a line before the last
// (records come in the order cells finish).
TEST_F(Records, UnstableFlagsExchangedAgainstTheirInstancesAreRefused) {
  const std::vector<std::string> lines = lines_of(read_file(ref / "cells.jsonl"));
  for (std::size_t k = 2; k < lines.size(); ++k) {  // line k, a record with another after it
    const json j = json::parse(imr::engine::unsealed_json(lines[k - 1]));
    for (std::size_t o = 0; o < j["unstable"].size(); ++o) {
      std::string f = j["unstable"][o].get<std::string>();
      const std::size_t one = f.find('1'), zero = f.find('0');
      if (one == std::string::npos || zero == std::string::npos) continue;
      std::swap(f[one], f[zero]);
      const fs::path out = damaged("exchanged", [&](const fs::path& file) {
        reseal_line(file, k, [&](json& e) { e["unstable"][o] = f; });
      });
      expect_refused(out, std::to_string(k), "against its unstable flag");
      return;
    }
  }
  FAIL() << "no record before the last has unlike flags";
}

TEST_F(Records, TwoSwappedCellIndicesAreRefused) {
  const fs::path out = damaged("swapped", [&](const fs::path& f) {
    const std::vector<std::string> lines = lines_of(read_file(f));
    const auto cell = [&](std::size_t k) { return json::parse(imr::engine::unsealed_json(lines.at(k - 1)))["cell"]; };
    const json a = cell(2), b = cell(3);
    reseal_line(f, 2, [&](json& j) { j["cell"] = b; });
    reseal_line(f, 3, [&](json& j) { j["cell"] = a; });
  });
  expect_refused(out, "2", "map row of the point");
}

TEST_F(Records, DropDamagedComputesTheDamagedCellsAgain) {
  const fs::path out = damaged("drop", [](const fs::path& f) {
    std::vector<std::string> lines = lines_of(read_file(f));
    lines.at(3).replace(lines.at(3).size() - 5, 1, "#");
    lines.at(5).insert(20, "x");
    write_file(f, joined(lines));
  });
  const auto r = run_imrobust({"run", study.string(), "--out", out.string(), "--no-render", "--resume", "--drop-damaged"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("dropped 2 damaged records"), std::string::npos) << r.err;
  for (const char* f : {"map.csv", "observers.csv", "samples.csv", "instances.csv"})
    EXPECT_EQ(read_file(out / f), read_file(ref / f)) << f;
  EXPECT_EQ(json::parse(read_file(out / "manifest.json"))["run"]["cells_computed"].get<int>(), 2);
  // Without --resume the flag is a usage error.
  EXPECT_EQ(run_imrobust({"run", study.string(), "--out", out.string(), "--drop-damaged"}).status, 2);
}

TEST_F(Records, MergeRefusesAnEditedShardAndTellsHowToRepairIt) {
  std::vector<std::string> shards;
  for (int k = 1; k <= 2; ++k) {
    shards.push_back((dir / ("shard" + std::to_string(k))).string());
    ASSERT_EQ(run_imrobust(run_args(study, shards.back(), {"--shard", std::to_string(k) + "/2"})).status, 0);
  }
  // A value of an instance row of shard 2's first record, the checksum as it was.
  {
    const fs::path f = fs::path(shards[1]) / "cells.jsonl";
    std::vector<std::string> lines = lines_of(read_file(f));
    std::string& l = lines.at(1);
    const std::size_t at = l.find(",converged,", l.find("\"instances\"")) + 11;
    l.replace(at, 1, l[at] == '9' ? "8" : "9");
    write_file(f, joined(lines));
  }
  const auto merge = [&] {
    return run_imrobust({"merge", shards[0], shards[1], "--out", (dir / "merged").string(), "--quiet", "--no-render"});
  };
  const auto m = merge();
  EXPECT_EQ(m.status, 2) << m.err;
  EXPECT_NE(m.err.find("shard2/cells.jsonl:2: damaged record (checksum mismatch"), std::string::npos) << m.err;
  EXPECT_FALSE(fs::exists(dir / "merged" / "instances.csv"));
  // The command it prints repairs the shard; the merge then gives the
  // reference run's files.
  const std::size_t hint = m.err.find("again run\n  ");
  ASSERT_NE(hint, std::string::npos) << m.err;
  std::string command = m.err.substr(hint + 12);
  command = command.substr(0, command.find('\n'));
  ASSERT_EQ(command.rfind("imrobust run ", 0), 0u) << command;
  ASSERT_EQ(std::system((std::string(IMROBUST_EXE) + command.substr(8) + " --quiet --no-render").c_str()), 0)
      << command;
  const auto again = merge();
  ASSERT_EQ(again.status, 0) << again.err;
  for (const char* f : {"map.csv", "observers.csv", "samples.csv", "instances.csv"})
    EXPECT_EQ(read_file(dir / "merged" / f), read_file(ref / f)) << f;
}

// A forged header's shard indexed merge's table of shards out of bounds.
TEST_F(Records, AHeaderWithAnImpossibleShardIsRefused) {
  std::vector<std::string> shards;
  for (int k = 1; k <= 2; ++k) {
    shards.push_back((dir / ("shard" + std::to_string(k))).string());
    ASSERT_EQ(run_imrobust(run_args(study, shards.back(), {"--shard", std::to_string(k) + "/2"})).status, 0);
  }
  reseal_line(fs::path(shards[1]) / "cells.jsonl", 1, [](json& h) { h["shard"] = {5, 2}; });
  const auto m = run_imrobust({"merge", shards[0], shards[1], "--out", (dir / "merged").string(), "--quiet"});
  EXPECT_EQ(m.status, 2) << m.err;
  EXPECT_NE(m.err.find("cells.jsonl:1: not an imrobust records header (shard 5/2 is not K/N with 1 <= K <= N"),
            std::string::npos)
      << m.err;
  EXPECT_EQ(run_imrobust(run_args(study, dir / "s", {"--shard", "1/2000000000"})).status, 2);
}

TEST(RecordLines, SealDetectsEveryByteFlippedAndEveryCut) {
  const std::string line = imr::engine::sealed_line(R"({"cell":3,"map":["a,b\n"]})");
  ASSERT_EQ(line.back(), '\n');
  const std::string body = line.substr(0, line.size() - 1);
  EXPECT_EQ(imr::engine::unsealed_json(body), R"({"cell":3,"map":["a,b\n"]})");
  for (std::size_t k = 0; k < body.size(); ++k) {
    std::string flipped = body;
    flipped[k] = char(flipped[k] ^ 0x04);
    EXPECT_THROW(imr::engine::unsealed_json(flipped), std::runtime_error) << k;
    EXPECT_THROW(imr::engine::unsealed_json(body.substr(0, k)), std::runtime_error) << k;
  }
}

}  // namespace
