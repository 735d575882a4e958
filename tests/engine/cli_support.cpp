#include "cli_support.h"

#include <gtest/gtest.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace imr::test {

namespace fs = std::filesystem;

static std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::size_t record_count(const fs::path& file) {
  std::ifstream in(file);
  std::size_t lines = 0;
  for (std::string line; std::getline(in, line) && !in.eof();) ++lines;
  return lines > 0 ? lines - 1 : 0;  // less the header
}

void keep_records(const fs::path& file, std::size_t records) {
  const std::string text = read_file(file);
  std::size_t end = 0;
  for (std::size_t k = 0; k <= records; ++k) end = text.find('\n', end) + 1;
  write_file(file, text.substr(0, end));
}

nlohmann::json manifest_of_results(const fs::path& dir) {
  std::ifstream in(dir / "manifest.json");
  nlohmann::json j = nlohmann::json::parse(in);
  j.erase("run");
  j["build"].erase("lane_width");
  j["build"].erase("lane_type");
  j["study"]["run"].erase("lanes");
  j.erase("overrides");
  return j;
}

fs::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::temp_directory_path() / "imrobust_engine_test" /
                       (std::string(info->test_suite_name()) + "." + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

CommandResult run_imrobust(const std::vector<std::string>& args) {
  const fs::path dir = fs::temp_directory_path() / "imrobust_engine_test";
  fs::create_directories(dir);
  const fs::path out = dir / ("stdout." + std::to_string(::getpid()) + "." + std::to_string(std::rand()));
  const fs::path err = dir / ("stderr." + std::to_string(::getpid()) + "." + std::to_string(std::rand()));
  std::string cmd = quote(IMROBUST_EXE);
  // Appended apart: GCC 12 warns (-Wrestrict, a false positive) on " " + std::string&&.
  for (const std::string& a : args) {
    cmd += ' ';
    cmd += quote(a);
  }
  cmd += " >" + quote(out.string()) + " 2>" + quote(err.string());
  const int raw = std::system(cmd.c_str());
  CommandResult r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = read_file(out);
  r.err = read_file(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

int spawn_imrobust(const std::vector<std::string>& args, const fs::path& out, const fs::path& err) {
  std::vector<std::string> words = {IMROBUST_EXE};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, IMROBUST_EXE, &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? int(pid) : -1;
}

int wait_imrobust(int pid, long* max_rss_kb) {
  int raw = 0;
  struct rusage use {};
  if (::wait4(pid, &raw, 0, &use) != pid) return -1000;
  if (max_rss_kb) *max_rss_kb = use.ru_maxrss;
  return WIFEXITED(raw) ? WEXITSTATUS(raw) : WIFSIGNALED(raw) ? -WTERMSIG(raw) : -1000;
}

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

std::string read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::vector<CsvRow> read_csv(const std::filesystem::path& p) {
  using Row = CsvRow;
  std::istringstream in(read_file(p));
  std::string line;
  std::vector<std::string> cols;
  std::vector<Row> rows;
  // Every field, the empty ones at the end of a row too.
  auto split = [](const std::string& s) {
    std::vector<std::string> v;
    std::size_t from = 0;
    for (std::size_t comma; (comma = s.find(',', from)) != std::string::npos; from = comma + 1)
      v.push_back(s.substr(from, comma - from));
    v.push_back(s.substr(from));
    return v;
  };
  if (std::getline(in, line)) cols = split(line);
  while (std::getline(in, line)) {
    const auto v = split(line);
    Row r;
    for (std::size_t k = 0; k < cols.size() && k < v.size(); ++k) r[cols[k]] = v[k];
    rows.push_back(r);
  }
  return rows;
}

}  // namespace imr::test
