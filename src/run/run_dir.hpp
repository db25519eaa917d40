#pragma once
// The run directory: one owner for its layout (file names), the summary.json and thermo.csv
// schemas, and a run's status read from its files. The runner writes through these names;
// `rodpile analyze`, `rodpile status`, the sweep, its exported cluster scripts and the Python
// module read through them. The README's table lists every file.
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace rodpile::rundir {

// File names inside a run directory.
inline constexpr const char* kConfig = "config.toml";             ///< the resolved config
inline constexpr const char* kConfigInput = "config.input.toml";  ///< a sweep point's input
inline constexpr const char* kSummary = "summary.json";
inline constexpr const char* kThermo = "thermo.csv";
inline constexpr const char* kLog = "log.txt";
inline constexpr const char* kCheckpoint = "checkpoint.bin";
inline constexpr const char* kNout = "collapse_nout.csv";
inline constexpr const char* kLiftNout = "lift_nout.csv";  ///< the lift stage's N_out(t), kNoutHeader
inline constexpr const char* kFinal = "final.dump";
inline constexpr const char* kLastGood = "last_good.dump";
inline constexpr const char* kTraj = "traj";
inline constexpr const char* kAnalysis = "analysis";
inline constexpr const char* kStderr = "stderr.txt";  ///< a sweep point's captured stderr

/// thermo.csv's header (its columns, in order) and collapse_nout.csv's.
inline constexpr const char* kThermoHeader =
    "step,time,stage,ke_trans,ke_rot,elastic,contacts,floor_contacts,sliding_fraction,spring_cap_fraction,"
    "opening_fraction,max_overlap,max_speed,wall_s\n";
inline constexpr const char* kNoutHeader = "step,time,stage_time,n_out,f\n";

/// "<stage>.dump" and "<stage>.contacts.dump": the state and contacts at a stage's end.
std::string stage_dump(const std::string& stage);
std::string stage_contacts(const std::string& stage);
/// "traj/frame.<step, 12 digits>.dump[.gz]" and "traj/contacts.<...>.dump[.gz]".
std::string frame_file(std::int64_t step, bool gz);
std::string contacts_file(std::int64_t step, bool gz);

/// A trajectory frame on disk.
struct Frame {
  std::int64_t step = 0;
  std::filesystem::path dump, contacts;  ///< contacts empty when the run wrote none
};
/// traj/frame.<step>.dump[.gz] with their contact dumps, in step order.
std::vector<Frame> list_frames(const std::filesystem::path& run);

/// What a run directory holds, from its files alone:
///   missing    no such directory;
///   empty      no run in it (no summary.json, no checkpoint);
///   running    a live process holds its lock (.rodpile.lock);
///   failed     summary.json says "status": "failed" (a blow-up; or a failed write, which a
///              resume redoes once there is room);
///   resumable  a checkpoint, not finished: `rodpile run --resume` continues it;
///   stopped    a summary.json, not finished, and no checkpoint: it must start again;
///   done       summary.json says "status": "done".
enum class Status { Missing, Empty, Running, Failed, Resumable, Stopped, Done };
inline constexpr Status kStatuses[] = {Status::Missing,   Status::Empty,   Status::Running, Status::Failed,
                                       Status::Resumable, Status::Stopped, Status::Done};
const char* status_name(Status s);
Status status(const std::filesystem::path& run);

/// summary.json of a run directory. Throws InputError naming the file when it is missing or
/// not a JSON object.
nlohmann::json read_summary(const std::filesystem::path& run);

/// A stage's entry in a summary: the last entry of that name that finished ("status": "done"),
/// the one whose <stage>.dump lies in the directory (a later stage of the same name overwrites
/// it); nullptr when none did. The one lookup rule for every reader.
const nlohmann::json* find_stage(const nlohmann::json& summary, const std::string& name);

/// A stage result's number (NaN when the stage or the key is absent or not a number).
double stage_number(const nlohmann::json& summary, const std::string& stage, const std::string& key);

/// A CSV log (thermo.csv, collapse_nout.csv): its header's columns and the rows' fields.
struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  /// The column's index; throws InputError naming the file and the column when it has none.
  std::size_t column(const std::string& name) const;
  std::string path;
};
/// Read a CSV log; rows with a different field count than the header are refused with the
/// line number (a log is written whole lines at a time).
CsvTable read_csv(const std::filesystem::path& path);

}  // namespace rodpile::rundir
