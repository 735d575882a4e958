#include "engine/pipeline.h"

#include <fstream>
#include <iostream>
#include <sstream>

#include "engine/output.h"

namespace imr::engine {

namespace fs = std::filesystem;

namespace {

void report(const StudyError& e) {
  for (const StudyIssue& i : e.issues) std::cerr << i.text() << "\n";
  std::cerr << "imrobust: " << e.issues.size() << " problem" << (e.issues.size() == 1 ? "" : "s")
            << " in the study; nothing was run\n";
}

}  // namespace

std::optional<Study> load_or_report(const std::string& path, const std::vector<std::string>& sets, StudySource* src) {
  StudySource s{path.empty() ? "<built-in default.toml>" : path, sets, {}};
  try {
    if (path.empty()) {
      s.text = default_study_text();
    } else {
      std::error_code ec;
      if (fs::is_directory(path, ec) || !std::ifstream(path, std::ios::binary))
        return load_study(path, sets);  // reports the directory or the unreadable file
      std::ifstream in(path, std::ios::binary);
      std::stringstream text;
      text << in.rdbuf();
      s.text = text.str();
    }
    Study st = load_study(s.path, sets, s.text);
    if (src) *src = std::move(s);
    return st;
  } catch (const StudyError& e) {
    report(e);
    return std::nullopt;
  }
}

std::optional<Study> load_or_report(const StudySource& src) {
  try {
    return load_study(src.path, src.sets, src.text);
  } catch (const StudyError& e) {
    report(e);
    return std::nullopt;
  }
}

nlohmann::json manifest_head(const Study& st, const std::string& command) {
  nlohmann::json observers = nlohmann::json::array();
  for (const ObserverChoice& o : st.observers) observers.push_back(o.label);
  nlohmann::json j;
  j["tool"] = "imrobust";
  j["command"] = command;
  j["study_name"] = st.name;
  j["study_file"] = st.source;
  j["study"] = st.resolved;
  j["overrides"] = st.overrides;
  j["observers"] = observers;
  return j;
}

}  // namespace imr::engine
