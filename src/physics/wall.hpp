#pragma once
// Walls: rigid surfaces the rods' end caps touch, with their own contact law (physics/
// contact_law.hpp). Pure geometry and motion; the engine (engine/simulation.cpp) evaluates the
// caps against every wall, and the config ([floor], [[walls]]) builds them.
//
// Why only the caps: for a plane, the inside of a cylinder and the inside of a cone the distance
// from a backbone point to the surface is a concave function along the backbone (linear for the
// plane; R(z) - r with r = |(x, y)| convex for the others), so the deepest point of a backbone is
// always one of its ends, as with the paper's floor. A cap is the sphere of radius d/2 around an
// end. Walls of finite extent ([z_lo, z_hi] for cylinders and cones) test the same two sites:
// a cap whose centre lies outside the extent does not touch the surface (but may touch a rim).
// A plate (rect) is not such a surface: a backbone can pass over its edge with both ends beyond
// it, so a plate tests four more sites, the backbone's closest point to each of its edges
// (rect_edge_site). Likewise a cylinder or cone of finite extent has rims, circles a backbone can
// lean on or pass under: two more sites, the backbone's nearest point to each rim (cone_rim_site).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "core/vec3.hpp"
#include "geometry/segment_distance.hpp"
#include "physics/contact_law.hpp"

namespace rodpile {

/// plane: all points x with (x - origin).normal = 0, rods on the side the normal points to.
/// rect: a finite plate in such a plane, |(x - origin).edge_u| <= half_u and likewise along
///       edge_v = normal x edge_u, touched from either side, its edges and corners too.
/// cone: the surface r = R(z) about the vertical axis through origin (a thin wall, touched from
///       inside and outside), with
///       R(z) = radius + slope (z - origin.z); slope = 0 is a cylinder, slope > 0 a hopper that
///       widens upwards (slope = tan of the half-opening angle).
enum class WallShape : std::uint8_t { plane, cone, rect };

struct Wall {
  static constexpr double kUnbounded = std::numeric_limits<double>::infinity();
  int id = 0;        ///< stable identity (0: the floor; histories and outputs refer to it)
  std::string name;  ///< for outputs (thermo.csv columns wall_<name>_f[xyz])
  WallShape shape = WallShape::plane;
  Vec3 origin;                    ///< plane: a point on it; cone: a point on its axis [d]
  Vec3 normal{0, 0, 1};           ///< plane, rect: unit normal (a plane's towards the rods) [-]
  Vec3 edge_u{1, 0, 0};           ///< rect: unit vector along its first side, normal to `normal` [-]
  double half_u = 0, half_v = 0;  ///< rect: half its side lengths along edge_u and normal x edge_u [d]
  double radius = 0;              ///< cone: radius at z = origin.z [d]
  double slope = 0;               ///< cone: dR/dz [-]
  double z_lo = -kUnbounded;      ///< cone: lowest height the wall spans, at rest [d]
  double z_hi = kUnbounded;       ///< cone: highest height the wall spans, at rest [d]
  ContactParams law{.cn = 2.0, .ct = 2.0};  ///< the floor's damping (c = 2), rod-rod mu and gamma
  Vec3 velocity;                            ///< translation velocity while moving [d/tau]
  double move_start = kUnbounded;           ///< simulation time the motion starts [tau]
  double move_stop = kUnbounded;  ///< simulation time it stops [tau] (the wall then stays where it is)
  bool operator==(const Wall& o) const {
    return id == o.id && name == o.name && shape == o.shape && same(origin, o.origin) &&
           same(normal, o.normal) && same(edge_u, o.edge_u) && half_u == o.half_u && half_v == o.half_v &&
           radius == o.radius && slope == o.slope && z_lo == o.z_lo && z_hi == o.z_hi && law == o.law &&
           same(velocity, o.velocity) && move_start == o.move_start && move_stop == o.move_stop;
  }

 private:
  static bool same(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }
};

/// How far the wall has moved at time t: velocity (min(t, move_stop) - move_start), 0 before
/// move_start [d]. Exactly zero for a wall that never moves.
inline Vec3 wall_shift(const Wall& w, double t) {
  const double moved = std::min(t, w.move_stop) - w.move_start;
  return moved > 0.0 ? moved * w.velocity : Vec3{};
}

/// The wall's velocity at time t [d/tau].
inline Vec3 wall_velocity(const Wall& w, double t) {
  return (t >= w.move_start && t < w.move_stop) ? w.velocity : Vec3{};
}

/// A site (a cap's centre) against a wall: its distance to the surface and the unit normal
/// from the wall towards the site. touching: the wall spans the site and gap < the cap radius.
struct WallGap {
  bool touching = false;
  double gap = 0;  ///< distance from the site to the surface [d]
  Vec3 n;          ///< unit normal, from the wall to the site
};

/// site: the cap's centre; shift: wall_shift at this time; radius: the cap's radius d/2 [d].
inline WallGap wall_gap(const Wall& w, const Vec3& shift, const Vec3& site, double radius) {
  WallGap g;
  if (w.shape == WallShape::plane) {
    // For the floor (normal (0,0,1), origin (0,0,z_f), no shift) this is site.z - z_f exactly.
    g.gap = dot(site - (w.origin + shift), w.normal);
    g.n = w.normal;
    g.touching = g.gap < radius;
    return g;
  }
  if (w.shape == WallShape::rect) {
    // The nearest point of the plate: the site's projection clamped to the rectangle. Over the
    // face the normal is +-normal (the side the site is on); beyond it, from the nearest edge or
    // corner point to the site.
    const Vec3 p = site - (w.origin + shift);
    const Vec3 ev = cross(w.normal, w.edge_u);
    const double a = dot(p, w.edge_u), b = dot(p, ev), h = dot(p, w.normal);
    const double ac = std::clamp(a, -w.half_u, w.half_u), bc = std::clamp(b, -w.half_v, w.half_v);
    if (ac == a && bc == b) {
      g.gap = std::fabs(h);
      g.n = h >= 0.0 ? w.normal : -w.normal;
    } else {
      const Vec3 r = p - ac * w.edge_u - bc * ev;
      g.gap = norm(r);
      if (!(g.gap > 0.0)) return g;
      g.n = r / g.gap;
    }
    g.touching = g.gap < radius;
    return g;
  }
  const double z = site.z - shift.z;  // the site's height in the wall's rest frame
  if (!(z >= w.z_lo && z <= w.z_hi)) return g;
  const double rx = site.x - (w.origin.x + shift.x), ry = site.y - (w.origin.y + shift.y);
  const double r = std::sqrt(rx * rx + ry * ry);
  // The surface line in the (r, z) half-plane, R(z) = radius + slope (z - z0), has the unit normal
  // (cos a, -sin a) outwards with tan a = slope; the site's distance to it is (R - r) cos a.
  const double c = 1.0 / std::sqrt(1.0 + w.slope * w.slope), s = w.slope * c;
  // A thin wall, touched from either side: a site outside (R < r) is pushed outwards (before,
  // only the inside existed, and a cap outside within the extent was thrown in with an overlap
  // above d/2).
  const double signed_gap = (w.radius + w.slope * (z - w.origin.z) - r) * c;
  g.gap = std::fabs(signed_gap);
  if (!(g.gap < radius) || !(r > 0.0)) return g;  // on the axis: no direction (and far from the wall)
  g.n = signed_gap >= 0.0 ? Vec3{-c * rx / r, -c * ry / r, s} : Vec3{c * rx / r, c * ry / r, -s};
  g.touching = true;
  return g;
}

/// Contact sites of a rod against a wall, each with its own history slot: 0 and 1 the end caps
/// (at s = -l/2, +l/2; spheres use 0), for a plate 2 + e the backbone against edge e, for a
/// cylinder or cone of finite extent 2 + 2 k + j the rim at z_lo (k = 0) or z_hi (k = 1), against
/// the part of the backbone before (j = 0) or after (j = 1) its point nearest the axis.
inline constexpr int kCapSites = 2, kRectEdgeSites = 4, kRimSites = 4;
inline bool has_rims(const Wall& w) {
  return w.shape == WallShape::cone && (std::isfinite(w.z_lo) || std::isfinite(w.z_hi));
}
inline int wall_sites(const Wall& w) {
  return w.shape == WallShape::rect ? kCapSites + kRectEdgeSites
         : has_rims(w)              ? kCapSites + kRimSites
                                    : kCapSites;
}

/// A backbone point against a wall: where on the backbone (s from the centre [d]), the point
/// itself (the centre of the sphere of radius d/2 that touches) and its gap.
struct WallSite {
  WallGap g;
  Vec3 site;
  double s = 0;
};

/// The backbone (centre x, unit axis u, half-length h > 0) against edge e (0-3) of plate w:
/// the closest points of the backbone and the edge (geometry/closest_points). It touches only
/// where the backbone's point lies strictly between its ends (at an end the cap is the site) and
/// is the backbone's nearest point of the plate's rim there: strictly inside edge e, or at the
/// corner where e starts when the edge before it ends there too (each corner belongs to one
/// edge: the edges run round the plate, e = 0: +e_u at v = -b, 1: +e_v at u = +a, 2: -e_u at
/// v = +b, 3: -e_v at u = -a). A backbone that crosses the plate's face is not seen (as a cap
/// cannot pass through a plate, a rod that reaches it does so at a cap or an edge first).
inline WallSite rect_edge_site(const Wall& w, const Vec3& shift, const Vec3& x, const Vec3& u, double h,
                               double radius, int e) {
  const Vec3 o = w.origin + shift, ev = cross(w.normal, w.edge_u);
  const auto edge = [&](int k, Vec3& c, Vec3& dir, double& half) {
    const int m = k & 3;
    dir = m == 0 ? w.edge_u : m == 1 ? ev : m == 2 ? -w.edge_u : -ev;
    half = (m & 1) ? w.half_v : w.half_u;
    const Vec3 out = m == 0 ? -ev : m == 1 ? w.edge_u : m == 2 ? ev : -w.edge_u;  // outward, in the plane
    c = o + ((m & 1) ? w.half_u : w.half_v) * out;
  };
  WallSite r;
  Vec3 c, dir;
  double half = 0;
  edge(e, c, dir, half);
  const SegmentClosest q = closest_points(x, u, h, c, dir, half);
  if (!(q.s1 > -h && q.s1 < h) || !(q.dist2 < radius * radius)) return r;
  if (!(q.s2 < half)) return r;  // the corner where e ends belongs to the next edge
  if (!(q.s2 > -half)) {
    // The corner where e starts: only if the previous edge's closest point is that corner too.
    Vec3 cp, dp;
    double hp = 0;
    edge(e + 3, cp, dp, hp);
    if (closest_points(x, u, h, cp, dp, hp).s2 < hp) return r;
  }
  const double gap = std::sqrt(q.dist2);
  if (!(gap > 0.0)) return r;
  r.s = q.s1;
  r.site = x + q.s1 * u;
  r.g.gap = gap;
  r.g.n = q.r / gap;
  r.g.touching = true;
  return r;
}

/// Rim site `site` (0-3: the rim at z_lo for 0 and 1, at z_hi for 2 and 3) of a cylinder or cone
/// w, the circle of radius R(z) about its axis at that height, against the backbone (centre x,
/// unit axis u, half-length h >= 0). A straight backbone can cross a circle's disc twice (a rod
/// across a tube's mouth rests on the rim at two points), so each rim has two sites: the part of
/// the backbone before its point s_v nearest the axis (even sites) and the part from it on (odd),
/// on each of which rho(s) is monotonic. Each site is that part's nearest point to the circle,
/// where closer than radius and not a cap's site already: strictly between the ends, or an end
/// whose cap centre lies beyond the extent (a cap within it touches the surface, which is nearer).
/// The part before s_v counts only where it is nearer than s_v itself (which belongs to the part
/// after: a rod touching the circle once, at s_v, touches it once). The distance
/// (rho(s) - R)^2 + (z(s) - z_rim)^2 has no closed-form minimum (a quartic), so it is sampled at 16
/// points over the part within radius of the rim's plane and refined by golden section around the
/// best: a deterministic function of its inputs, like every law here, to about 1e-9 of that
/// stretch in s.
inline WallSite cone_rim_site(const Wall& w, const Vec3& shift, const Vec3& x, const Vec3& u, double h,
                              double radius, int site) {
  WallSite r;
  const int rim = site >> 1, part = site & 1;
  const double zr = rim == 0 ? w.z_lo : w.z_hi;  // at rest
  if (!std::isfinite(zr)) return r;
  const double z0 = zr + shift.z, big_r = w.radius + w.slope * (zr - w.origin.z);
  const double px = x.x - (w.origin.x + shift.x), py = x.y - (w.origin.y + shift.y), pz = x.z - z0;
  // The stretch of the backbone within radius of the rim's plane.
  double sa = -h, sb = h;
  if (u.z != 0.0) {
    const double s1 = (-radius - pz) / u.z, s2 = (radius - pz) / u.z;
    sa = std::max(sa, std::min(s1, s2));
    sb = std::min(sb, std::max(s1, s2));
  } else if (!(std::fabs(pz) < radius)) {
    return r;
  }
  if (!(sa <= sb)) return r;
  // rho(s) = |(px, py) + s (ux, uy)| is convex, smallest at the vertex s_v: this site's part.
  const auto rho = [&](double s) { return std::hypot(px + s * u.x, py + s * u.y); };
  const auto f = [&](double s) {
    const double dr = rho(s) - big_r, dz = pz + s * u.z;
    return dr * dr + dz * dz;
  };
  const double uu = u.x * u.x + u.y * u.y;
  const double s_v = uu > 0.0 ? std::clamp(-(px * u.x + py * u.y) / uu, -h, h) : -h;
  if (part == 0) {
    if (!(s_v > sa)) return r;  // nothing of the backbone before s_v near the plane
    sb = std::min(sb, s_v);
  } else {
    sa = std::max(sa, s_v);
    if (!(sa <= sb)) return r;
  }
  // On the part rho is monotonic: further than radius from the circle at both ends (on the same
  // side of it), no contact.
  const double ra = rho(sa), rb = rho(sb);
  if (std::max(ra, rb) < big_r - radius || std::min(ra, rb) > big_r + radius) return r;
  constexpr int kSamples = 16;
  const auto at = [&](int k) {
    return k <= 0 ? sa : k >= kSamples - 1 ? sb : sa + (sb - sa) * k / (kSamples - 1);
  };
  double best_s = sa, best_f = f(sa);
  int best_k = 0;
  for (int k = 1; k < kSamples; ++k) {
    const double v = f(at(k));
    if (v < best_f) {
      best_f = v;
      best_s = at(k);
      best_k = k;
    }
  }
  if (sb > sa) {
    constexpr double kGolden = 0.6180339887498949;  // (sqrt 5 - 1) / 2
    double lo = at(best_k - 1), hi = at(best_k + 1);
    double m1 = hi - kGolden * (hi - lo), m2 = lo + kGolden * (hi - lo);
    double f1 = f(m1), f2 = f(m2);
    for (int it = 0; it < 44; ++it) {
      if (f1 <= f2) {
        hi = m2;
        m2 = m1;
        f2 = f1;
        m1 = hi - kGolden * (hi - lo);
        f1 = f(m1);
      } else {
        lo = m1;
        m1 = m2;
        f1 = f2;
        m2 = lo + kGolden * (hi - lo);
        f2 = f(m2);
      }
    }
    const double sm = 0.5 * (lo + hi), fm = f(sm);
    if (fm < best_f) {
      best_f = fm;
      best_s = sm;
    }
  }
  if (!(best_f < radius * radius)) return r;
  if (part == 0 && !(best_f < f(s_v))) return r;  // s_v and what is no nearer belong to part 1
  if (!(best_s > -h && best_s < h)) {
    // An end: the rim's only if its cap lies beyond the extent (else the surface is its site).
    const double zc = x.z + best_s * u.z - shift.z;
    if (zc >= w.z_lo && zc <= w.z_hi) return r;
  }
  const double qx = px + best_s * u.x, qy = py + best_s * u.y, q = std::hypot(qx, qy);
  if (!(q > 0.0)) return r;  // on the axis: no nearest point of the rim
  const Vec3 p = x + best_s * u;
  const Vec3 on_rim{w.origin.x + shift.x + big_r * qx / q, w.origin.y + shift.y + big_r * qy / q, z0};
  const Vec3 dv = p - on_rim;
  const double gap = norm(dv);
  if (!(gap > 0.0 && gap < radius)) return r;
  r.s = best_s;
  r.site = p;
  r.g.gap = gap;
  r.g.n = dv / gap;
  r.g.touching = true;
  return r;
}

/// Site `site` (0 .. wall_sites(w) - 1) of a rod against wall w: a cap (x +- h u), a plate's
/// edge or a cone's rim. radius: d/2 [d].
inline WallSite wall_site(const Wall& w, const Vec3& shift, const Vec3& x, const Vec3& u, double h,
                          double radius, int site) {
  if (site >= kCapSites) {
    if (w.shape == WallShape::cone) return cone_rim_site(w, shift, x, u, h, radius, site - kCapSites);
    if (!(h > 0.0)) return WallSite{};
    return rect_edge_site(w, shift, x, u, h, radius, site - kCapSites);
  }
  WallSite r;
  r.s = site == 0 ? -h : h;
  r.site = x + r.s * u;
  r.g = wall_gap(w, shift, r.site, radius);
  return r;
}

/// The contact of one cap with a wall, eqs. (1)-(3) with the wall's law: overlap, the contact
/// point (midway in the overlap), and the force and torque on the rod.
struct WallEval {
  bool touching = false;
  double overlap = 0;  ///< [d]
  Vec3 n;              ///< unit normal from the wall to the rod
  Vec3 point;          ///< contact point [d]
  Vec3 f;              ///< force on the rod [k_n d]
  Vec3 t;              ///< torque on the rod about its centre [k_n d^2]
  ContactForce cf;
};

/// The contact of a touching site (g = wall_gap(wl, shift, site, radius) with g.touching):
///  com, v, w: the rod's centre [d], velocity [d/tau] and angular velocity [1/tau]
///  site: the cap's centre; radius: d/2; vwall: wall_velocity now
///  xi: the contact's tangential spring, advanced by dt (0: evaluate only)
inline WallEval wall_contact(const Wall& wl, const WallGap& g, const Vec3& vwall, double radius,
                             const Vec3& com, const Vec3& site, const Vec3& v, const Vec3& w, Vec3& xi,
                             double dt) {
  WallEval e;
  e.touching = true;
  e.n = g.n;
  e.overlap = radius - g.gap;
  // Written so that the floor's point is (site.x, site.y, site.z - radius + overlap/2) bitwise.
  e.point = (site - radius * g.n) + (0.5 * e.overlap) * g.n;
  const Vec3 a = e.point - com;
  const Vec3 vrel = (v + cross(w, a)) - vwall;
  e.cf = contact_force(wl.law, g.n, e.overlap, vrel, xi, dt);
  e.f = e.cf.fn + e.cf.ft;
  e.t = cross(a, e.f) - wl.law.gamma * w;
  return e;
}

/// wall_gap, then wall_contact when the site touches (shift: wall_shift now).
inline WallEval eval_wall(const Wall& wl, const Vec3& shift, const Vec3& vwall, double radius,
                          const Vec3& com, const Vec3& site, const Vec3& v, const Vec3& w, Vec3& xi,
                          double dt) {
  const WallGap g = wall_gap(wl, shift, site, radius);
  return g.touching ? wall_contact(wl, g, vwall, radius, com, site, v, w, xi, dt) : WallEval{};
}

}  // namespace rodpile
