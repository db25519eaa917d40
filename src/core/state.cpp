#include "core/state.hpp"

#include <numbers>

namespace rodpile {

double RodShape::volume() const {
  const double pi = std::numbers::pi;
  return pi * diameter * diameter * length / 4.0 + pi * diameter * diameter * diameter / 6.0;
}

double excluded_volume(const RodShape& shape) {
  const double pi = std::numbers::pi, d = shape.diameter, l = shape.length;
  return 4.0 * pi / 3.0 * d * d * d + 2.0 * pi * d * d * l + 0.5 * pi * d * l * l;
}

double random_contact_phi(const RodShape& shape, double contacts) {
  return contacts * shape.volume() / excluded_volume(shape);
}

RodShape RodShape::uniform(double diameter, double length, double mass) {
  // Uniform density: cylinder (mass m_c) plus two hemispheres (mass m_h each).
  const double pi = std::numbers::pi;
  const double r = 0.5 * diameter;
  const double vc = pi * r * r * length;
  const double vh = 2.0 / 3.0 * pi * r * r * r;
  const double rho = mass / (vc + 2.0 * vh);
  const double mc = rho * vc, mh = rho * vh;
  RodShape s;
  s.diameter = diameter;
  s.length = length;
  s.mass = mass;
  // Hemisphere about its own COM (3r/8 from the flat face) has I = (83/320) m r^2 normal to its
  // axis; shifted to the rod centre at distance l/2 + 3r/8 this gives the textbook expression
  // I_perp = m_c(l^2/12 + r^2/4) + 2 m_h (2r^2/5 + l^2/4 + 3 l r/8).
  s.inertia_perp = mc * (length * length / 12.0 + r * r / 4.0) +
                   2.0 * mh * (2.0 * r * r / 5.0 + length * length / 4.0 + 3.0 * length * r / 8.0);
  // The hemispheres' term is written as in I_perp, so a sphere (l = 0) gets I_par == I_perp
  // exactly: its free rotation then has no spin term (no second sincos per step).
  s.inertia_axial = mc * r * r / 2.0 + 2.0 * mh * (2.0 * r * r / 5.0);
  return s;
}

void State::resize(std::size_t n) {
  id.resize(n);
  pos.resize(n);
  quat.resize(n);
  vel.resize(n);
  angmom.resize(n);
  image.resize(n);
}

void State::add_rod(std::int64_t rod_id, const Vec3& x, const Quat& q) {
  id.push_back(rod_id);
  pos.push_back(x);
  quat.push_back(q);
  vel.push_back({});
  angmom.push_back({});
  image.push_back({0, 0, 0});
}

Vec3 State::omega(std::size_t i) const { return omega_from_angmom(shape, axis(i), angmom[i]); }

Vec3 State::angmom_from_omega(std::size_t i, const Vec3& w) const {
  const Vec3 u = axis(i);
  const double wu = dot(w, u);
  return shape.inertia_perp * w + (shape.inertia_axial - shape.inertia_perp) * wu * u;
}

Vec3 State::unwrapped(std::size_t i) const {
  Vec3 x = pos[i];
  for (int k = 0; k < 3; ++k) x[k] += image[i][k] * box.length(k);
  return x;
}

double State::kinetic_translational() const {
  double e = 0;
  for (const auto& v : vel) e += norm2(v);
  return 0.5 * shape.mass * e;
}

double State::kinetic_rotational() const {
  double e = 0;
  for (std::size_t i = 0; i < size(); ++i) e += dot(omega(i), angmom[i]);
  return 0.5 * e;
}

}  // namespace rodpile
