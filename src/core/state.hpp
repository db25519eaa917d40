#pragma once
// The dynamical state of a rod assembly: everything a checkpoint must hold except the
// contact histories (those live in engine/ContactStore) and the RNG state.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/box.hpp"
#include "core/quat.hpp"
#include "core/vec3.hpp"

namespace rodpile {

/// Shape and inertia of the (monodisperse) rods. Units: d = 1, masses in units of the rod mass.
struct RodShape {
  double diameter = 1.0;       ///< d [length unit]
  double length = 0.0;         ///< backbone length l, cylinder without caps [d]; 0 = sphere
  double mass = 1.0;           ///< m per rod [mass unit]; default 1 for every l (docs/model.md)
  double inertia_perp = 0.1;   ///< I_perp about an axis through the COM normal to the backbone [m d^2]
  double inertia_axial = 0.1;  ///< I_par about the backbone [m d^2]

  double half_length() const { return 0.5 * length; }
  double radius() const { return 0.5 * diameter; }
  /// Volume of one spherocylinder, pi d^2 l/4 + pi d^3/6 [d^3].
  double volume() const;
  /// Set mass and both moments of inertia for a uniform solid spherocylinder of total mass m.
  static RodShape uniform(double diameter, double length, double mass);
};

/// Exact excluded volume of two randomly oriented spherocylinders of diameter d and backbone l
/// (Onsager): v_ex = (4 pi / 3) d^3 + 2 pi d^2 l + (pi / 2) d l^2 [d^3].
double excluded_volume(const RodShape& shape);

/// The density at which a rod placed at random overlaps `contacts` others on average,
/// phi = contacts v_p / v_ex (the random contact equation, Philipse 1996) [-].
double random_contact_phi(const RodShape& shape, double contacts);

/// Structure-of-arrays state. Index i is the rod's slot; id[i] its stable identity (slots are
/// never reordered, so today id[i] == i for generated systems, but files may carry any ids).
struct State {
  Box box;
  RodShape shape;
  std::vector<std::int64_t> id;
  std::vector<Vec3> pos;                  ///< centre of mass [d]
  std::vector<Quat> quat;                 ///< orientation, axis = R(q) e_z
  std::vector<Vec3> vel;                  ///< COM velocity [d / tau], tau = sqrt(m/k_n)
  std::vector<Vec3> angmom;               ///< angular momentum, lab frame [m d^2 / tau]
  std::vector<std::array<int, 3>> image;  ///< periodic image counters (unwrapped = pos + image*L)
  double time = 0.0;                      ///< simulated time [tau]
  std::int64_t step = 0;

  std::size_t size() const { return pos.size(); }
  void resize(std::size_t n);
  /// Append a rod at rest.
  void add_rod(std::int64_t rod_id, const Vec3& x, const Quat& q);

  Vec3 axis(std::size_t i) const { return axis_of(quat[i]); }
  /// Lab-frame angular velocity omega = I^-1 L of the axisymmetric rod [1/tau].
  Vec3 omega(std::size_t i) const;
  /// Lab-frame angular momentum for a given angular velocity.
  Vec3 angmom_from_omega(std::size_t i, const Vec3& w) const;
  /// Position with the periodic images undone [d].
  Vec3 unwrapped(std::size_t i) const;
  double kinetic_translational() const;
  double kinetic_rotational() const;
};

/// Angular velocity of an axisymmetric body with axis u: omega = L/I_perp + (1/I_par - 1/I_perp)(L.u)u.
inline Vec3 omega_from_angmom(const RodShape& s, const Vec3& u, const Vec3& L) {
  const double lu = dot(L, u);
  return L / s.inertia_perp + (1.0 / s.inertia_axial - 1.0 / s.inertia_perp) * lu * u;
}

}  // namespace rodpile
