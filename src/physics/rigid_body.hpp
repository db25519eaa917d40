#pragma once
// Rigid-body kinematics of axisymmetric rods.
#include "core/quat.hpp"
#include "core/vec3.hpp"

namespace rodpile {

/// Exact torque-free motion of a symmetric top over a time dt. With the lab-frame angular momentum
/// L constant, the axis u precesses about L at the rate |L|/I_perp while the body spins about u at
/// (1/I_par - 1/I_perp)(L.u): R(t) = exp(t [L/I_perp]x) R0 exp(t c [e_z]x). Used as the drift
/// of the kick-drift-kick splitting, which makes the rotational integrator symplectic and
/// second order. I_perp, I_par in [m d^2], L in [m d^2/tau], dt in [tau].
inline Quat free_rotation(const Quat& q, const Vec3& L, double inv_iperp, double spin_rate, double dt) {
  const Quat ql = quat_from_rotation_vector((dt * inv_iperp) * L);
  // A sphere (I_par == I_perp exactly, RodShape::uniform) has no spin term: qb would be the identity,
  // and ql * q * 1 is ql * q (up to the sign of zero components).
  if (spin_rate == 0.0) return normalized(ql * q);
  const double lu = dot(L, axis_of(q));
  const Quat qb = quat_from_rotation_vector(Vec3{0, 0, dt * spin_rate * lu});
  return normalized(ql * q * qb);
}

}  // namespace rodpile
