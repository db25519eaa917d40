#include "analysis/run_analysis.hpp"

#include <cmath>
#include <cstdio>

#include "analysis/common.hpp"

namespace rodpile::analysis {

std::string frame_name_for_time(double time) {
  char b[32];
  std::snprintf(b, sizeof b, "t%06lld", static_cast<long long>(std::llround(time)));
  return b;
}

RunAnalyzer::RunAnalyzer(std::filesystem::path out_dir, AnalysisParams params)
    : dir_(std::move(out_dir)), params_(std::move(params)) {
  std::filesystem::create_directories(dir_);
}

void RunAnalyzer::freeze_defaults(const State& st) {
  if (std::isnan(params_.y_lo)) params_.y_lo = st.box.lo.y;
  if (std::isnan(params_.y_hi)) params_.y_hi = st.box.hi.y;
  if (std::isnan(params_.z0)) params_.z0 = estimate_floor_z(st);
}

void RunAnalyzer::set_reference(const State& settled) {
  reference_ = settled;
  freeze_defaults(settled);
}

const FrameAnalysis& RunAnalyzer::add_frame(const State& st, const ContactList& contacts,
                                            const std::string& name) {
  if (!first_) first_ = st;
  // Without a reference yet, fix the floor from the first frame but leave y to each frame's box
  // (the walls are still there, N_out = 0 anyway).
  if (!reference_ && std::isnan(params_.z0)) params_.z0 = estimate_floor_z(st);
  last_ = analyze_frame(st, contacts, params_, reference_ ? &*reference_ : nullptr);
  rows_.push_back(scalar_row(last_));
  const double ylo = std::isnan(params_.y_lo) ? st.box.lo.y : params_.y_lo;
  const double yhi = std::isnan(params_.y_hi) ? st.box.hi.y : params_.y_hi;
  fout_.push_back(std::isnan(params_.tube_r)
                      ? count_outside(st, ylo, yhi)
                      : count_outside_tube(st, params_.tube_cx, params_.tube_cy, params_.tube_r));
  if (name.empty()) return last_;
  write_frame_analysis(dir_ / name, last_);
  return named_[name] = last_;
}

void RunAnalyzer::finish() {
  write_series_csv(dir_ / "series.csv", rows_);
  write_fout_csv(dir_ / "fout.csv", fout_);
  if (reference_)
    write_meta_json(dir_ / "meta.json", *reference_, params_);
  else if (first_)
    write_meta_json(dir_ / "meta.json", *first_, params_);
}

FrameAnalysis write_average(const std::filesystem::path& out_dir, const std::string& name,
                            const std::vector<FrameAnalysis>& frames) {
  FrameAnalysis a = average_frames(frames);
  write_frame_analysis(out_dir / name, a);
  return a;
}

}  // namespace rodpile::analysis
