#include "run/run_dir.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <regex>
#include <sstream>

#include "engine/simulation.hpp"  // InputError
#include "io/dir_lock.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace rodpile::rundir {

std::string stage_dump(const std::string& stage) { return stage + ".dump"; }
std::string stage_contacts(const std::string& stage) { return stage + ".contacts.dump"; }

namespace {
std::string step_digits(std::int64_t step) {
  char b[32];
  std::snprintf(b, sizeof b, "%012lld", static_cast<long long>(step));
  return b;
}
}  // namespace

std::string frame_file(std::int64_t step, bool gz) {
  return std::string(kTraj) + "/frame." + step_digits(step) + ".dump" + (gz ? ".gz" : "");
}
std::string contacts_file(std::int64_t step, bool gz) {
  return std::string(kTraj) + "/contacts." + step_digits(step) + ".dump" + (gz ? ".gz" : "");
}

std::vector<Frame> list_frames(const fs::path& run) {
  std::map<std::int64_t, Frame> m;
  const fs::path t = run / kTraj;
  std::error_code ec;
  if (!fs::is_directory(t, ec)) return {};
  static const std::regex re(R"(^(frame|contacts)\.([0-9]+)\.dump(\.gz)?$)");
  for (const auto& e : fs::directory_iterator(t)) {
    const std::string name = e.path().filename().string();
    std::smatch sm;
    if (!std::regex_match(name, sm, re)) continue;
    const std::int64_t step = std::stoll(sm[2].str());
    Frame& f = m[step];
    f.step = step;
    (sm[1].str() == "frame" ? f.dump : f.contacts) = e.path();
  }
  std::vector<Frame> v;
  for (auto& [s, f] : m)
    if (!f.dump.empty()) v.push_back(f);
  return v;
}

const char* status_name(Status s) {
  switch (s) {
    case Status::Missing:
      return "missing";
    case Status::Empty:
      return "empty";
    case Status::Running:
      return "running";
    case Status::Failed:
      return "failed";
    case Status::Resumable:
      return "resumable";
    case Status::Stopped:
      return "stopped";
    case Status::Done:
      return "done";
  }
  return "?";
}

Status status(const fs::path& run) {
  std::error_code ec;
  if (!fs::is_directory(run, ec)) return Status::Missing;
  std::string st;
  bool have_summary = false;
  if (fs::exists(run / kSummary, ec)) {
    have_summary = true;
    std::ifstream in(run / kSummary);
    const json j = json::parse(in, nullptr, false);
    if (j.is_object()) st = j.value("status", "");
  }
  if (st == "done") return Status::Done;
  if (io::lock_holder(run.string())) return Status::Running;
  if (st == "failed") return Status::Failed;
  if (fs::exists(run / kCheckpoint, ec)) return Status::Resumable;
  return have_summary ? Status::Stopped : Status::Empty;
}

json read_summary(const fs::path& run) {
  const fs::path p = run / kSummary;
  std::ifstream in(p);
  if (!in)
    throw InputError(p.string() +
                     ": cannot read (no summary.json: not a run directory, or it never started)");
  json j = json::parse(in, nullptr, false);
  if (!j.is_object()) throw InputError(p.string() + ": not a JSON object (damaged?)");
  return j;
}

const json* find_stage(const json& summary, const std::string& name) {
  if (!summary.is_object() || !summary.contains("stages") || !summary["stages"].is_array()) return nullptr;
  const json* found = nullptr;
  for (const auto& s : summary["stages"])
    if (s.is_object() && s.value("name", "") == name && s.value("status", "") == "done") found = &s;
  return found;
}

double stage_number(const json& summary, const std::string& stage, const std::string& key) {
  const json* s = find_stage(summary, stage);
  if (!s || !s->contains(key) || !(*s)[key].is_number()) return std::numeric_limits<double>::quiet_NaN();
  return (*s)[key].get<double>();
}

std::size_t CsvTable::column(const std::string& name) const {
  for (std::size_t k = 0; k < columns.size(); ++k)
    if (columns[k] == name) return k;
  throw InputError(path + ": no column '" + name + "'");
}

CsvTable read_csv(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot read");
  CsvTable t;
  t.path = path.string();
  const auto split = [](const std::string& line) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (!line.empty() && line.back() == ',') f.emplace_back();
    return f;
  };
  std::string line;
  if (!std::getline(in, line)) throw InputError(path.string() + ": empty (no header)");
  t.columns = split(line);
  for (std::size_t n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    std::vector<std::string> f = split(line);
    if (f.size() != t.columns.size())
      throw InputError(path.string() + ":" + std::to_string(n) + ": " + std::to_string(f.size()) +
                       " fields, the header has " + std::to_string(t.columns.size()));
    t.rows.push_back(std::move(f));
  }
  return t;
}

}  // namespace rodpile::rundir
