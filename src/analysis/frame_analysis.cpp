#include "analysis/frame_analysis.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "analysis/common.hpp"
#include "io/atomic_file.hpp"

namespace rodpile::analysis {

namespace {

void put(ScalarSet& s, const std::string& k, double v) { s[k].add(v); }

/// The file's text built by `fill`, then written whole with every error checked (io::WriteError).
void write_out(const std::filesystem::path& path, const std::function<void(std::ostream&)>& fill) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  io::write_text_atomic(path.string(), fill);
}

// Numbers in CSV: 10 significant digits, NaN as "nan" (numpy and csv+float read it).
std::string num(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

}  // namespace

FrameAnalysis analyze_frame(const State& st, const ContactList& contacts, const AnalysisParams& prm,
                            const State* reference) {
  FrameAnalysis fa;
  fa.time = st.time;
  fa.step = st.step;
  if (!prm.label.empty()) fa.info["label"] = prm.label;
  const State& base = reference ? *reference : st;
  const double y_lo = std::isnan(prm.y_lo) ? base.box.lo.y : prm.y_lo;
  const double y_hi = std::isnan(prm.y_hi) ? base.box.hi.y : prm.y_hi;
  const double z0 = std::isnan(prm.z0) ? estimate_floor_z(base) : prm.z0;
  ScalarSet& s = fa.scalars;

  put(s, "N", static_cast<double>(st.size()));
  put(s, "l", st.shape.length);
  put(s, "mu", prm.mu);
  put(s, "g", prm.g);
  put(s, "z0", z0);
  put(s, "y_lo", y_lo);
  put(s, "y_hi", y_hi);
  put(s, "ke_trans_per_rod", st.size() ? st.kinetic_translational() / st.size() : 0.0);
  put(s, "ke_rot_per_rod", st.size() ? st.kinetic_rotational() / st.size() : 0.0);

  // Fig. 4
  const OutsideCount out = std::isnan(prm.tube_r)
                               ? count_outside(st, y_lo, y_hi)
                               : count_outside_tube(st, prm.tube_cx, prm.tube_cy, prm.tube_r);
  put(s, "n_out", static_cast<double>(out.n_out));
  put(s, "f_out", out.f);

  // Table 1
  const PackingFraction pf = packing_fraction(st, z0, prm.slab_lo, prm.slab_hi);
  const double h_max = pf.h_max;
  put(s, "h_max", h_max);
  put(s, "phi", pf.phi);
  put(s, "phi_bulk", pf.phi_bulk);
  if (!std::isnan(prm.phi0)) {
    put(s, "phi0", prm.phi0);
    put(s, "compaction", compaction(prm.phi0, pf.phi));
    put(s, "compaction_bulk", compaction(prm.phi0, pf.phi_bulk));
  }

  // Fig. 6
  fa.orientation = orientation_stats(st, prm.orientation_bins);
  put(s, "mean_cos2", fa.orientation.mean_cos2());
  put(s, "order_parameter", fa.orientation.order_parameter());
  put(s, "order_parameter_err", fa.orientation.order_parameter_error());

  // Fig. 7
  const RodContacts rc = count_rod_contacts(st, contacts);
  const ContactSummary cs = summarize_contacts(rc);
  put(s, "side_per_rod", cs.side_per_rod);
  put(s, "end_per_rod", cs.end_per_rod);
  put(s, "floor_per_rod", cs.floor_per_rod);
  put(s, "z_per_rod", cs.z_per_rod);
  put(s, "frac_both_ends", cs.frac_both_ends);
  put(s, "frac_both_ends_floor", cs.frac_both_ends_floor);
  put(s, "frac_one_end", cs.frac_one_end);
  put(s, "frac_rattlers", cs.frac_rattlers);
  put(s, "z_isostatic_8_2f", 8.0 + 2.0 * cs.frac_both_ends);
  put(s, "contacts_unmatched", static_cast<double>(rc.n_unmatched));
  fa.contacts = contact_profile(st, rc, z0, h_max, prm.n_bins);

  // Figs. 9, 12, network
  const RodRodSummary rr = rod_rod_summary(contacts);
  put(s, "contacts_rod_rod", static_cast<double>(rr.contacts));
  put(s, "sliding_fraction", rr.sliding_fraction);
  put(s, "fn_mean", rr.fn_mean);
  put(s, "ft_mean", rr.ft_mean);
  put(s, "overlap_mean", rr.overlap_mean);
  put(s, "overlap_max", rr.overlap_max);
  const FloorSummary fl = floor_summary(contacts);
  put(s, "contacts_floor", static_cast<double>(fl.contacts));
  put(s, "floor_fn_mean", fl.fn_mean);
  put(s, "floor_sliding_fraction", fl.sliding_fraction);
  {  // the Coulomb cap: the kinds of flagged contact, and slip over the slip window
    const SlipSummary sl = slip_summary(contacts, prm.mu, prm.kt, prm.slip_threshold);
    put(s, "spring_cap_fraction", sl.fraction(sl.spring_cap));
    put(s, "damping_cap_fraction", sl.fraction(sl.damping_cap));
    put(s, "opening_fraction", sl.fraction(sl.opening));
    put(s, "slipping_fraction", sl.fraction(sl.slipping));
    put(s, "strong_sliding_fraction", sl.strong_fraction(sl.strong_sliding));
    put(s, "strong_slipping_fraction", sl.strong_fraction(sl.strong_slipping));
    put(s, "strong_contact_fraction", sl.fraction(sl.strong));
    put(s, "slip_mean", sl.slip_mean);
    put(s, "slip_q50", sl.slip_q50);
    put(s, "slip_q90", sl.slip_q90);
    put(s, "slip_q99", sl.slip_q99);
    put(s, "slip_max", sl.slip_max);
    put(s, "mobilisation_mean", sl.mobilisation_mean);
    put(s, "slip_threshold", prm.slip_threshold);
    put(s, "slip_window", prm.slip_window);
    fa.mobilisation = mobilisation_histogram(contacts, prm.mu, prm.kt);
  }
  put(s, "floor_overlap_max", fl.overlap_max);
  const double weight = static_cast<double>(st.size()) * st.shape.mass * prm.g;
  put(s, "floor_load_over_weight", weight > 0 ? fl.fn_total_z / weight : nan());
  fa.forces = force_profile(contacts, z0, h_max, prm.mu, prm.n_bins);
  fa.pressure = pressure_profile(st, contacts, z0, h_max, prm.g, prm.n_bins);
  {
    const double dz = prm.z_bin > 0 ? prm.z_bin : 5.0;
    double zmax = prm.z_max;
    if (!(zmax > 0)) zmax = std::max(dz, std::ceil((h_max + st.shape.half_length() + 1.0) / dz) * dz);
    const int nz = std::max(1, static_cast<int>(std::lround(zmax / dz)));
    fa.sliding_z = sliding_profile_z(contacts, z0, BinAxis{"z", "d", 0.0, nz * dz, nz}, prm.slip_threshold);
  }

  // Fig. 11 and run-out
  fa.com = side_view(st);
  const RunOut ro = run_out(st, y_lo, y_hi, z0, prm.touch_tol);
  put(s, "runout", ro.runout);
  put(s, "runout_relative", ro.relative);
  put(s, "runout_max", ro.runout_max);
  put(s, "runout_all_max", ro.runout_all_max);
  put(s, "runout_y_p01", ro.y_p01);
  put(s, "runout_y_p99", ro.y_p99);
  put(s, "n_foot", static_cast<double>(ro.n_foot));

  // Fig. 10
  if (reference) {
    fa.strain = atomic_strain(*reference, st, prm.strain, z0);
    fa.com_ref = side_view(*reference);
    double sum = 0;
    for (std::size_t i = 0; i < fa.strain->shear.size(); ++i)
      if (fa.strain->valid[i]) sum += fa.strain->shear[i];
    const double nv = static_cast<double>(fa.strain->n_valid);
    put(s, "strain_mean", nv > 0 ? sum / nv : nan());
    put(s, "strain_cutoff", fa.strain->cutoff);
    put(s, "strain_valid_fraction", reference->size() ? nv / reference->size() : nan());
  }
  return fa;
}

void merge_frames(FrameAnalysis& into, const FrameAnalysis& from) {
  into.contacts.merge(from.contacts);
  into.forces.merge(from.forces);
  into.pressure.merge(from.pressure);
  into.sliding_z.merge(from.sliding_z);
  into.mobilisation.merge(from.mobilisation);
  into.orientation.merge(from.orientation);
  merge_scalars(into.scalars, from.scalars);
  into.time = std::max(into.time, from.time);
  into.step = std::max(into.step, from.step);
  into.frames += from.frames;
  for (const auto& [k, v] : from.info)
    if (!into.info.count(k) || into.info[k] != v)
      into.info[k] = into.info.count(k) ? into.info[k] + ";" + v : v;
  into.com.clear();
  into.com_ref.clear();
  into.strain.reset();
}

FrameAnalysis average_frames(const std::vector<FrameAnalysis>& frames) {
  if (frames.empty()) return {};
  FrameAnalysis a = frames.front();
  a.com.clear();
  a.com_ref.clear();
  a.strain.reset();
  for (std::size_t k = 1; k < frames.size(); ++k) merge_frames(a, frames[k]);
  return a;
}

std::map<std::string, double> scalar_row(const FrameAnalysis& fa) {
  std::map<std::string, double> r;
  for (const auto& [k, v] : fa.scalars) r[k] = v.mean();
  r["time"] = fa.time;
  r["step"] = static_cast<double>(fa.step);
  return r;
}

void write_profile_csv(const std::filesystem::path& path, const Profile& p) {
  write_out(path, [&](std::ostream& f) {
    const BinAxis& ax = p.axis();
    f << ax.name << "_lo," << ax.name << "_hi," << ax.name;
    for (const ProfileColumn& c : p.columns()) f << ',' << c.name;
    f << ",samples\n";
    for (int b = 0; b < p.bins(); ++b) {
      f << num(ax.edge(b)) << ',' << num(ax.edge(b + 1)) << ',' << num(ax.centre(b));
      for (int c = 0; c < static_cast<int>(p.columns().size()); ++c) f << ',' << num(p.value(c, b));
      f << ',' << num(p.columns().empty() ? 0.0 : p.count(0, b)) << '\n';
    }
  });
}

void write_fout_csv(const std::filesystem::path& path, const std::vector<OutsideCount>& series) {
  write_out(path, [&](std::ostream& f) {
    f << "time,n,n_out,f\n";
    for (const OutsideCount& c : series)
      f << num(c.time) << ',' << c.n << ',' << c.n_out << ',' << num(c.f) << '\n';
  });
}

void write_series_csv(const std::filesystem::path& path,
                      const std::vector<std::map<std::string, double>>& rows) {
  std::set<std::string> keys;
  for (const auto& r : rows)
    for (const auto& [k, v] : r) keys.insert(k);
  keys.erase("time");
  keys.erase("step");
  write_out(path, [&](std::ostream& f) {
    f << "time,step";
    for (const auto& k : keys) f << ',' << k;
    f << '\n';
    for (const auto& r : rows) {
      auto get = [&](const std::string& k) {
        const auto it = r.find(k);
        return it == r.end() ? nan() : it->second;
      };
      f << num(get("time")) << ',' << num(get("step"));
      for (const auto& k : keys) f << ',' << num(get(k));
      f << '\n';
    }
  });
}

void write_meta_json(const std::filesystem::path& path, const State& st, const AnalysisParams& prm) {
  nlohmann::json j;
  j["l"] = st.shape.length;
  j["d"] = st.shape.diameter;
  j["N"] = st.size();
  j["mass"] = st.shape.mass;
  j["v_p"] = st.shape.volume();
  j["Lx"] = st.box.length(0);
  j["Ly"] = st.box.length(1);
  j["Lz"] = st.box.length(2);
  j["mu"] = prm.mu;
  j["g"] = prm.g;
  j["phi0"] = prm.phi0;
  j["y_lo"] = prm.y_lo;
  j["y_hi"] = prm.y_hi;
  j["z0"] = prm.z0;
  j["label"] = prm.label;
  write_out(path, [&](std::ostream& f) { f << j.dump(2) << '\n'; });
}

void write_frame_analysis(const std::filesystem::path& dir, const FrameAnalysis& fa) {
  std::filesystem::create_directories(dir);
  {
    nlohmann::json j;
    j["time"] = fa.time;
    j["step"] = fa.step;
    j["frames"] = fa.frames;
    for (const auto& [k, v] : fa.info) j["info"][k] = v;
    for (const auto& [k, v] : fa.scalars) {
      j["scalars"][k] = v.mean();
      if (v.n > 1) {
        j["scalars_std"][k] = v.stddev();
        j["scalars_n"][k] = v.n;
      }
    }
    write_out(dir / "summary.json", [&](std::ostream& f) { f << j.dump(2) << '\n'; });
  }
  {
    write_out(dir / "orientation.csv", [&](std::ostream& f) {
      const OrientationStats& o = fa.orientation;
      f << "cos_lo,cos_hi,cos,density,count\n";
      for (int k = 0; k < o.n_bins; ++k)
        f << num(double(k) / o.n_bins) << ',' << num(double(k + 1) / o.n_bins) << ','
          << num((k + 0.5) / o.n_bins) << ',' << num(o.density(k)) << ',' << num(o.counts[k]) << '\n';
    });
  }
  write_profile_csv(dir / "contacts_profile.csv", fa.contacts);
  write_profile_csv(dir / "forces_profile.csv", fa.forces);
  write_profile_csv(dir / "pressure_profile.csv", fa.pressure);
  write_profile_csv(dir / "sliding_z.csv", fa.sliding_z);
  write_profile_csv(dir / "mobilisation.csv", fa.mobilisation);
  if (!fa.com.empty()) {
    write_out(dir / "com.csv", [&](std::ostream& f) {
      f << "id,x,y,z\n";
      for (const SideViewPoint& p : fa.com)
        f << p.id << ',' << num(p.x) << ',' << num(p.y) << ',' << num(p.z) << '\n';
    });
  }
  if (fa.strain) {
    // Rows follow the reference's slots; current coordinates are looked up by id in com.
    std::map<std::int64_t, const SideViewPoint*> now;
    for (const SideViewPoint& p : fa.com) now[p.id] = &p;
    write_out(dir / "strain.csv", [&](std::ostream& f) {
      f << "id,x_ref,y_ref,z_ref,x,y,z,shear,d2min,neighbors,valid\n";
      const StrainResult& sr = *fa.strain;
      for (std::size_t i = 0; i < fa.com_ref.size(); ++i) {
        const SideViewPoint& r = fa.com_ref[i];
        const auto it = now.find(r.id);
        const double x = it != now.end() ? it->second->x : nan();
        const double y = it != now.end() ? it->second->y : nan();
        const double z = it != now.end() ? it->second->z : nan();
        f << r.id << ',' << num(r.x) << ',' << num(r.y) << ',' << num(r.z) << ',' << num(x) << ',' << num(y)
          << ',' << num(z) << ',' << num(sr.shear[i]) << ',' << num(sr.d2min[i]) << ',' << sr.neighbors[i]
          << ',' << int(sr.valid[i]) << '\n';
      }
    });
  }
}

}  // namespace rodpile::analysis
