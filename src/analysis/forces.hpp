#pragma once
// Figs. 9 and 12 and the force-network statistics: contact forces, sliding and overlaps per
// height bin. Every rod-rod contact is binned by the height of its contact point, h = z_point - z0;
// floor contacts (id_j = -1, friction mu_W) are kept out of the profiles and summarised apart.
#include "analysis/profile.hpp"
#include "core/contact_record.hpp"
#include "core/state.hpp"

namespace rodpile::analysis {

/// Columns, per bin of h/h_max of the contact point:
///   contacts (per frame), h_mean [d], fn_mean = <|f_n|>, ft_mean = <|f_t|>, ft_over_mu = <|f_t|>/mu,
///   ft_over_fn = <|f_t|/|f_n|>, mobilised = <|f_t|/(mu |f_n|)>, sliding_fraction, overlap_mean,
///   overlap_max (largest overlap), fn_max (largest |f_n|).
/// mu <= 0 leaves ft_over_mu and mobilised empty (NaN).
Profile force_profile(const ContactList& contacts, double z0, double h_max, double mu, int n_bins);

/// Fig. 12 uses absolute height: sliding fraction of rod-rod contacts in bins of z - z0 on `axis`.
/// Columns: contacts (per frame), sliding_fraction (at the Coulomb cap in the last step),
/// spring_cap_fraction (the trial spring alone over the cap), slipping_fraction (slip over the
/// slip window above slip_threshold [d]).
Profile sliding_profile_z(const ContactList& contacts, double z0, const BinAxis& axis,
                          double slip_threshold = 1e-3);

/// How the rod-rod contacts of one frame stand against the Coulomb cap (docs/analysis.md).
/// A flagged (sliding) contact is one of three kinds: spring at the cap (the trial spring alone
/// exceeded mu |f_n|), damping over the cap (only spring plus damping did), opening (f_n <= 0,
/// so the cap is zero). Slipping: the slip accumulated over the run's slip window (the length the
/// cap took off the trial spring, ContactRecord::slip) exceeds `threshold` [d]. "strong": the
/// contacts with |f_n| > 0.1 <|f_n|>, which carry the load.
struct SlipSummary {
  std::size_t contacts = 0, sliding = 0, spring_cap = 0, damping_cap = 0, opening = 0, slipping = 0;
  std::size_t strong = 0, strong_sliding = 0, strong_slipping = 0;
  double slip_mean = 0;                                           ///< <slip> over all rod-rod contacts [d]
  double slip_q50 = 0, slip_q90 = 0, slip_q99 = 0, slip_max = 0;  ///< quantiles of slip [d]
  double mobilisation_mean = 0;  ///< <k_t |xi| / (mu |f_n|)> over contacts with f_n > 0
  double fraction(std::size_t k) const {
    return contacts ? static_cast<double>(k) / static_cast<double>(contacts) : 0.0;
  }
  double strong_fraction(std::size_t k) const {
    return strong ? static_cast<double>(k) / static_cast<double>(strong) : 0.0;
  }
};
SlipSummary slip_summary(const ContactList& contacts, double mu, double kt, double threshold);

/// Distribution of the mobilisation k_t |xi| / (mu |f_n|) of the rod-rod contacts with f_n > 0,
/// in n_bins on [0, 1.25) (1 = spring at the cap; values beyond go to the last bin). Columns:
/// contacts (all), contacts_strong (|f_n| > 0.1 <|f_n|>), as counts per frame.
Profile mobilisation_histogram(const ContactList& contacts, double mu, double kt, int n_bins = 25);

struct FloorSummary {
  std::size_t contacts = 0;
  double fn_mean = 0;  ///< <|f_n|> [k_n d]
  double ft_mean = 0;  ///< <|f_t|> [k_n d]
  double sliding_fraction = 0;
  double overlap_mean = 0, overlap_max = 0;  ///< [d]
  double fn_total_z = 0;  ///< sum of f_z over floor contacts: the column's weight at rest [k_n d]
};
FloorSummary floor_summary(const ContactList& contacts);

struct RodRodSummary {
  std::size_t contacts = 0;
  std::size_t sliding = 0;
  double sliding_fraction = 0;
  double fn_mean = 0, ft_mean = 0;
  double overlap_mean = 0, overlap_max = 0;
};
RodRodSummary rod_rod_summary(const ContactList& contacts);

}  // namespace rodpile::analysis
