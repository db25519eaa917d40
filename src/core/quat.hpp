#pragma once
// Unit quaternions for rod orientation. Convention: q = (w, x, y, z), scalar first, and the
// rod axis in the lab frame is u = R(q) e_z (the body z axis is the backbone).
#include <cmath>

#include "core/vec3.hpp"

namespace rodpile {

struct Quat {
  double w = 1, x = 0, y = 0, z = 0;
};

constexpr Quat operator*(const Quat& a, const Quat& b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

inline double norm(const Quat& q) { return std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z); }

inline Quat normalized(const Quat& q) {
  const double n = norm(q);
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}

/// Half-angles x <= this [rad] take the Taylor series of cos x and sin x / x below; beyond it libm.
inline constexpr double kSmallHalfAngle = 0.0625;

/// cos x and sin x / x for |x| <= kSmallHalfAngle, by their Taylor series through x^8: the first
/// terms left out, x^10/10! and x^10/11!, are below 3e-19 there (the x^8 terms are not, 6e-15 and
/// 6e-16), so the result is libm's to rounding (tested to 2^-52 relative, 1-2 ulp). The rotation of every rod
/// in every step takes this path
/// (|omega| dt is ~1e-2 rad or less), where a libm sincos call cost 5 % of a step.
inline void small_angle_cos_sinc(double x, double& c, double& sinc) {
  const double x2 = x * x;
  c = 1.0 + x2 * (-1.0 / 2 + x2 * (1.0 / 24 + x2 * (-1.0 / 720 + x2 * (1.0 / 40320))));
  sinc = 1.0 + x2 * (-1.0 / 6 + x2 * (1.0 / 120 + x2 * (-1.0 / 5040 + x2 * (1.0 / 362880))));
}

/// Rotation by angle |phi| (radians) about axis phi/|phi|.
inline Quat quat_from_rotation_vector(const Vec3& phi) {
  const double a = norm(phi);
  if (a < 1e-300) return {1, 0, 0, 0};
  const double x = 0.5 * a;
  if (x <= kSmallHalfAngle) [[likely]] {
    double c, sinc;
    small_angle_cos_sinc(x, c, sinc);
    const double s = 0.5 * sinc;  // sin(x) / a
    return {c, s * phi.x, s * phi.y, s * phi.z};
  }
  const double s = std::sin(x) / a;
  return {std::cos(x), s * phi.x, s * phi.y, s * phi.z};
}

/// Rotate vector v by unit quaternion q: R(q) v.
constexpr Vec3 rotate(const Quat& q, const Vec3& v) {
  // t = 2 q_vec x v ; v' = v + w t + q_vec x t
  const Vec3 qv{q.x, q.y, q.z};
  const Vec3 t = 2.0 * cross(qv, v);
  return v + q.w * t + cross(qv, t);
}

/// Rod axis u = R(q) e_z, written out to save work in hot loops.
constexpr Vec3 axis_of(const Quat& q) {
  return {2.0 * (q.x * q.z + q.w * q.y), 2.0 * (q.y * q.z - q.w * q.x), 1.0 - 2.0 * (q.x * q.x + q.y * q.y)};
}

/// A quaternion whose axis_of() is the unit vector u (the spin about u is fixed by the
/// shortest-arc rotation from e_z).
inline Quat quat_from_axis(const Vec3& u) {
  const Vec3 ez{0, 0, 1};
  const double c = dot(ez, u);
  if (c < -1.0 + 1e-15) return {0, 1, 0, 0};  // 180 degrees about x
  const Vec3 a = cross(ez, u);
  const double w = 1.0 + c;
  return normalized(Quat{w, a.x, a.y, a.z});
}

}  // namespace rodpile
