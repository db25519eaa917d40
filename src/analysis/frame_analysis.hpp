#pragma once
// One call that computes every observable of the paper for one frame, the merge used to
// average frames and runs (`rodpile analyze --average`), and the writers of the analysis files
// (docs/analysis.md lists every file, its columns and units, and the figure it belongs to).
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "analysis/contacts.hpp"
#include "analysis/forces.hpp"
#include "analysis/orientation.hpp"
#include "analysis/outside.hpp"
#include "analysis/packing.hpp"
#include "analysis/pressure.hpp"
#include "analysis/profile.hpp"
#include "analysis/sideview.hpp"
#include "analysis/strain.hpp"
#include "core/contact_record.hpp"
#include "core/state.hpp"

namespace rodpile::analysis {

struct AnalysisParams {
  /// Original extent of the box in y (the walls that were removed). NaN: the reference state's
  /// box if one is given, else this state's box. Pass the settled state's box.lo.y / box.hi.y
  /// when the engine resizes the box after opening y.
  double y_lo = std::numeric_limits<double>::quiet_NaN();
  double y_hi = std::numeric_limits<double>::quiet_NaN();
  /// The tube of a tube-lift run (docs/walls.md): when tube_r is set, N_out counts the rods whose
  /// centre lies farther than tube_r from the axis through (tube_cx, tube_cy) instead of y [d].
  double tube_r = std::numeric_limits<double>::quiet_NaN();
  double tube_cx = 0, tube_cy = 0;
  /// Floor height [d]. NaN: estimate_floor_z() of the reference (else of this state).
  double z0 = std::numeric_limits<double>::quiet_NaN();
  double mu = 0;                 ///< inter-particle friction coefficient (for f_t / mu)
  double kt = 2.0 / 7.0;         ///< tangential stiffness [k_n] (for the mobilisation k_t |xi| / (mu |f_n|))
  double slip_threshold = 1e-3;  ///< a contact slips when its slip over the window exceeds this [d]
  double slip_window = 10.0;     ///< the run's output.slip_window [tau] (0: slip since each contact formed)
  double g = 1e-3;               ///< gravity magnitude [k_n d / m]
  double phi0 = std::numeric_limits<double>::quiet_NaN();  ///< initial volume fraction, for compaction
  int n_bins = 20;                                         ///< bins of h/h_max on [0, 1]
  int orientation_bins = 20;                               ///< bins of |cos theta| on [0, 1]
  double slab_lo = 0.25, slab_hi = 0.75;                   ///< bulk slab for phi_bulk, fractions of h_max
  double z_bin = 5.0;      ///< bin width of the absolute-height sliding profile [d]
  double z_max = 0;        ///< its top (z - z0) [d]; 0: from this frame (set it when averaging runs)
  double touch_tol = 0.1;  ///< floor-touching tolerance of the run-out [d]
  StrainParams strain;     ///< used when a reference state is given
  std::string label;       ///< free text copied into summary.json (e.g. run name)
};

struct FrameAnalysis {
  double time = 0;
  std::int64_t step = 0;
  int frames = 1;                           ///< frames merged into this one
  std::map<std::string, std::string> info;  ///< text metadata (label, ...)
  ScalarSet scalars;                        ///< every scalar observable (see docs/analysis.md)
  OrientationStats orientation;             ///< Fig. 6
  Profile contacts;                         ///< Fig. 7, per rod, bins of h/h_max
  Profile forces;                           ///< Figs. 9, 12 and network statistics, per contact
  Profile pressure;                         ///< Fig. 9, contact stress per slab
  Profile sliding_z;                        ///< Fig. 12, bins of absolute height z - z0
  Profile mobilisation;                     ///< k_t |xi| / (mu |f_n|) of the rod-rod contacts
  // Per-rod data (single frames only; dropped by merge_frames):
  std::vector<SideViewPoint> com;      ///< Fig. 11
  std::optional<StrainResult> strain;  ///< Fig. 10, with a reference
  std::vector<SideViewPoint> com_ref;  ///< reference positions, slot order of the reference
};

/// All observables of one frame. `reference` (optional) is the state just before the walls were
/// removed: it supplies the strain reference, and the defaults for y_lo, y_hi and z0.
FrameAnalysis analyze_frame(const State& st, const ContactList& contacts, const AnalysisParams& params,
                            const State* reference = nullptr);

/// Pool `from` into `into` (profiles: sums and counts; histogram: counts; scalars: running mean
/// and spread). Per-rod data of `into` is cleared. Throws std::invalid_argument on different bins.
void merge_frames(FrameAnalysis& into, const FrameAnalysis& from);

/// Average of several frames or runs (empty input gives an empty FrameAnalysis).
FrameAnalysis average_frames(const std::vector<FrameAnalysis>& frames);

/// Mean of every scalar, plus "time" and "step": one row of series.csv.
std::map<std::string, double> scalar_row(const FrameAnalysis& fa);

/// Write every file of one frame into `dir` (created): summary.json, orientation.csv,
/// contacts_profile.csv, forces_profile.csv, pressure_profile.csv, sliding_z.csv, mobilisation.csv, com.csv
/// and, with a reference, strain.csv.
void write_frame_analysis(const std::filesystem::path& dir, const FrameAnalysis& fa);

/// Profile as CSV: <axis>_lo, <axis>_hi, <axis>, one column per profile column, samples.
void write_profile_csv(const std::filesystem::path& path, const Profile& p);
/// f(t): time, step... columns time, n, n_out, f.
void write_fout_csv(const std::filesystem::path& path, const std::vector<OutsideCount>& series);
/// Scalar time series: columns time, step, then all other keys in alphabetical order.
void write_series_csv(const std::filesystem::path& path,
                      const std::vector<std::map<std::string, double>>& rows);
/// Run metadata for the plot scripts (l, N, mu, g, phi0, label, ...).
void write_meta_json(const std::filesystem::path& path, const State& st, const AnalysisParams& params);

}  // namespace rodpile::analysis
