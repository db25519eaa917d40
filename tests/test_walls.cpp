// Walls (physics/wall.hpp, the engine's wall slots): geometry, and whole-engine tests against
// analytic statics and dynamics (incline, rolling, ladder, pushed rod, hopper), plus the bitwise
// guarantees (threads, skin, checkpoints) with walls present.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <sstream>

#include "engine/simulation.hpp"
#include "io/checkpoint.hpp"
#include "io/vtk.hpp"
#include "protocol/generate.hpp"
#include "test_helpers.hpp"

using namespace rodpile;

namespace {

constexpr double kPi = std::numbers::pi;

/// An open box of 2000 d: room for the slides and the hopper.
State open_box(double length, double lbox = 1000.0) { return rodpile::testing::open_box_state(length, lbox); }

Wall plane(int id, Vec3 origin, Vec3 normal, double mu) {
  Wall w;
  w.id = id;
  w.name = "plane" + std::to_string(id);
  w.origin = origin;
  w.normal = normal / norm(normal);
  w.law.mu = mu;
  return w;
}

Wall cone(int id, Vec3 axis_point, double radius, double slope, double mu) {
  Wall w;
  w.id = id;
  w.name = "cone" + std::to_string(id);
  w.shape = WallShape::cone;
  w.origin = axis_point;
  w.radius = radius;
  w.slope = slope;
  w.law.mu = mu;
  return w;
}

/// The load of wall `id` in t (a reference into t: keep t alive).
const Thermo::WallLoad& load_of(const Thermo& t, int id) {
  for (const auto& w : t.walls)
    if (w.id == id) return w;
  throw std::logic_error("no wall " + std::to_string(id));
}

}  // namespace

// ----- geometry ------------------------------------------------------------------------------

// Plane: gap = (x - p).n; the floor's is x.z - z_f exactly. Cone: gap = (R(z) - r) cos(a) with
// R(z) = R0 + slope (z - z0), tan(a) = slope, normal (-cos a rhat, sin a); a cylinder is slope 0.
TEST(WallGeometry, PlaneAndConeDistancesAndNormals) {
  Wall floor;
  floor.origin = {0, 0, -0.3};
  const Vec3 site{12.345, -6.789, 0.123456789};
  const WallGap gf = wall_gap(floor, Vec3{}, site, 0.5);
  EXPECT_EQ(gf.gap, site.z - (-0.3));  // bitwise: the floor of the paper
  EXPECT_TRUE(gf.touching);
  const Wall tilted = plane(1, {1, 2, 3}, {1, 1, 1}, 0.1);
  const WallGap gt = wall_gap(tilted, Vec3{}, Vec3{2, 3, 4}, 0.5);
  EXPECT_NEAR(gt.gap, std::sqrt(3.0), 1e-15);
  EXPECT_FALSE(gt.touching);

  const double slope = 0.75, c = 1.0 / std::sqrt(1.0 + slope * slope), s = slope * c;  // cos a = 0.8
  Wall hop = cone(2, {1, -1, 10}, 4.0, slope, 0.1);
  const Vec3 p{1 + 3.0, -1 + 0.0, 12};  // r = 3, R(12) = 5.5
  const WallGap gc = wall_gap(hop, Vec3{}, p, 0.5);
  EXPECT_NEAR(gc.gap, (5.5 - 3.0) * c, 1e-15);
  EXPECT_FALSE(gc.touching);
  const Vec3 q{1 + 0.0, -1 - 5.2, 12};  // r = 5.2: gap 0.3 * 0.8 = 0.24 < 0.5
  const WallGap gq = wall_gap(hop, Vec3{}, q, 0.5);
  EXPECT_TRUE(gq.touching);
  EXPECT_NEAR(gq.gap, 0.3 * c, 1e-14);
  EXPECT_NEAR(gq.n.x, 0.0, 1e-15);
  EXPECT_NEAR(gq.n.y, c, 1e-15);  // towards the axis
  EXPECT_NEAR(gq.n.z, s, 1e-15);  // and up: a hopper carries weight
  // Extent, and motion: lifted by 3 the cone spans z in [z_lo + 3, z_hi + 3].
  hop.z_lo = 11.0;
  hop.z_hi = 13.0;
  EXPECT_TRUE(wall_gap(hop, Vec3{}, q, 0.5).touching);
  EXPECT_FALSE(wall_gap(hop, Vec3{0, 0, 3}, q, 0.5).touching);
  EXPECT_TRUE(wall_gap(hop, Vec3{0, 0, 3}, q + Vec3{0, 0, 3}, 0.5).touching);
  hop.velocity = {0, 0, 0.5};
  hop.move_start = 2.0;
  hop.move_stop = 8.0;
  EXPECT_EQ(wall_shift(hop, 1.0), Vec3{});
  EXPECT_EQ(wall_shift(hop, 4.0), (Vec3{0, 0, 1.0}));
  EXPECT_EQ(wall_shift(hop, 100.0), (Vec3{0, 0, 3.0}));
  EXPECT_EQ(wall_velocity(hop, 4.0), (Vec3{0, 0, 0.5}));
  EXPECT_EQ(wall_velocity(hop, 9.0), Vec3{});
}

// ----- whole engine against analytic results -------------------------------------------------

namespace {
/// A rod (l = 5) lying on a plane tilted by theta about y, its axis along the steepest descent:
/// both caps touch and it cannot roll, so it sticks for tan(theta) < mu and slides otherwise.
Simulation rod_on_incline(double theta, double mu, double g) {
  State st = open_box(5.0);
  const Vec3 n{std::sin(theta), 0, std::cos(theta)}, down{std::cos(theta), 0, -std::sin(theta)};
  const double delta = g * std::cos(theta) / 2.0;  // each cap's share of the weight, k_n = 1
  st.add_rod(0, (0.5 - delta) * n, quat_from_axis(down));
  ForceField ff;
  ff.walls.push_back(plane(1, {0, 0, 0}, n, mu));
  ff.gravity = {0, 0, -g};
  return Simulation(st, ff, EngineOptions{});
}
}  // namespace

// A tilted plane wall: the rod sticks for tan(theta) < mu (v -> 0, the wall carries the weight:
// load = (0, 0, -m g) within 1e-6 relative) and slides for tan(theta) > mu with
// a = g (sin(theta) - mu cos(theta)) along the slope, tolerance 1%.
TEST(Walls, RodSticksOnATiltedPlaneBelowTanThetaEqualsMuAndSlidesAbove) {
  const double g = 1e-3, theta = 20.0 * kPi / 180.0;  // tan(theta) = 0.364
  {
    Simulation sim = rod_on_incline(theta, 0.5, g);
    sim.run(30000);
    EXPECT_LT(norm(sim.state().vel[0]), 1e-8);
    const Thermo t = sim.thermo();  // load_of refers into it
    const Thermo::WallLoad& w = load_of(t, 1);
    EXPECT_EQ(w.contacts, 2);
    EXPECT_NEAR(w.force.x, 0.0, 1e-9);
    EXPECT_NEAR(w.force.z, -g, 1e-9);
  }
  {
    const double mu = 0.2;
    Simulation sim = rod_on_incline(theta, mu, g);
    sim.run(5000);  // the wall springs load
    const Vec3 v0 = sim.state().vel[0];
    const double t0 = sim.state().time;
    sim.run(10000);
    const Vec3 dv = sim.state().vel[0] - v0;
    const double a = norm(dv) / (sim.state().time - t0);
    const double expect = g * (std::sin(theta) - mu * std::cos(theta));
    EXPECT_NEAR(a, expect, 0.01 * expect);
    EXPECT_NEAR(dv.z / dv.x, -std::tan(theta), 1e-3);  // along the slope
  }
}

// A sphere on a tilted plane rolls without slipping when mu > (2/7) tan(theta) (solid sphere,
// I = m d^2/10) with a = g sin(theta) / (1 + I / (m rho^2)), rho = d/2 - delta/2 the lever arm
// of the contact point; with no rolling viscosity (gamma = 0). Tolerance 0.5%.
TEST(Walls, SphereRollsDownATiltedPlaneAtFiveSevenths) {
  const double g = 1e-3, theta = 20.0 * kPi / 180.0;
  State st = open_box(0.0);
  const Vec3 n{std::sin(theta), 0, std::cos(theta)};
  const double delta = g * std::cos(theta);
  st.add_rod(0, (0.5 - delta) * n, Quat{});
  ForceField ff;
  Wall w = plane(1, {0, 0, 0}, n, 0.5);
  w.law.gamma = 0.0;
  ff.walls.push_back(w);
  ff.gravity = {0, 0, -g};
  Simulation sim(st, ff, EngineOptions{});
  sim.run(5000);
  const Vec3 v0 = sim.state().vel[0];
  const double t0 = sim.state().time;
  sim.run(20000);
  const double a = norm(sim.state().vel[0] - v0) / (sim.state().time - t0);
  const double rho = 0.5 - delta / 2.0, I = st.shape.inertia_perp;
  const double expect = g * std::sin(theta) / (1.0 + I / rho / rho);
  EXPECT_NEAR(I, 0.1, 1e-12);
  EXPECT_NEAR(a, expect, 0.005 * expect);
  // Rolling, not sliding: the contact point is at rest, v = omega x (rho n).
  const Vec3 vc = sim.state().vel[0] + cross(sim.state().omega(0), -rho * n);
  EXPECT_LT(norm(vc), 1e-3 * norm(sim.state().vel[0]));
}

// A ladder in a tube: a rod (l = 10) stands in a vertical cylinder of radius R on the floor, its
// bottom cap on the floor, its top cap against the frictionless tube wall, in a plane through the
// axis. Statics about the floor contact point P_f: the wall's normal force N = m g (C_x - P_f,x) /
// (P_w,z - P_f,z), and the floor carries the weight m g and the friction N. Tolerances 1e-6
// relative (N from the contact points), 1% against the nominal geometry.
TEST(Walls, LadderInACylinderCarriesItsWeightToFloorAndWall) {
  const double g = 1e-3, l = 10.0, R = 5.0, r = 0.5;
  // Bottom cap centre B = (-R + r + 0.5 ... ) chosen so the top cap T touches the wall at x = R.
  const double dx = 6.0;  // horizontal extent of the backbone
  const double dz = std::sqrt(l * l - dx * dx);
  const Vec3 B{R - r - dx, 0, r}, T{R - r, 0, r + dz};
  State st = open_box(l);
  st.add_rod(0, 0.5 * (B + T), quat_from_axis((T - B) / l));
  ForceField ff;
  ff.floor_enabled = true;
  ff.floor.mu = 10.0;
  Wall tube = cone(1, {0, 0, 0}, R, 0.0, 0.0);
  ff.walls.push_back(tube);
  ff.gravity = {0, 0, -g};
  Simulation sim(st, ff, EngineOptions{});
  sim.run(40000);
  EXPECT_LT(norm(sim.state().vel[0]), 1e-9);
  const Thermo t = sim.thermo();
  const Thermo::WallLoad& lw = load_of(t, 1);
  const Thermo::WallLoad& lf = load_of(t, 0);
  ASSERT_EQ(lw.contacts, 1);
  ASSERT_EQ(lf.contacts, 1);
  Vec3 pw, pf;
  for (const ContactRecord& c : sim.contacts()) (contact_wall_id(c) == 1 ? pw : pf) = c.point;
  const Vec3 C = sim.state().pos[0];
  const double N = g * (C.x - pf.x) / (pw.z - pf.z);
  EXPECT_NEAR(lw.force.x, N, 1e-6 * N);  // the rod pushes the wall outwards (+x)
  EXPECT_NEAR(lw.force.z, 0.0, 1e-12);   // frictionless wall: no vertical load
  EXPECT_NEAR(lf.force.z, -g, 1e-6 * g);
  EXPECT_NEAR(lf.force.x, -N, 1e-6 * N);
  const double nominal = g * (dx / 2.0) / (dz + r);  // P_f at floor level, P_w at the top cap's height
  EXPECT_NEAR(N, nominal, 0.01 * nominal);
}

// A plane wall moving at constant speed v pushes a rod lying on the floor end-on: the rod then
// slides at v, and the wall carries the floor's sliding friction, load_x = -mu_f m g (1e-6
// relative); the wall has moved v (t - t_start).
TEST(Walls, MovingWallPushesARodAtItsSpeedAgainstFloorFriction) {
  const double g = 1e-3, v = 0.01, mu_f = 0.3;
  State st = open_box(4.0);
  st.add_rod(0, {3.0, 0, 0.5 - g / 2.0 / 2.0}, quat_from_axis(Vec3{1, 0, 0}));
  ForceField ff;
  ff.floor_enabled = true;
  ff.floor.mu = mu_f;
  Wall pusher = plane(1, {0, 0, 0}, {1, 0, 0}, 0.0);
  pusher.velocity = {v, 0, 0};
  pusher.move_start = 10.0;
  ff.walls.push_back(pusher);
  ff.gravity = {0, 0, -g};
  Simulation sim(st, ff, EngineOptions{});
  sim.run(40000);  // t = 400: the wall reached the rod's end cap at x = 0.5 after t = 60
  EXPECT_NEAR(sim.state().vel[0].x, v, 1e-6 * v);
  const Thermo t = sim.thermo();  // load_of refers into it
  const Thermo::WallLoad& w = load_of(t, 1);
  EXPECT_EQ(w.contacts, 1);
  EXPECT_NEAR(w.force.x, -mu_f * g, 1e-6 * mu_f * g);
  EXPECT_NEAR(wall_shift(sim.walls()[1], sim.state().time).x, v * (sim.state().time - 10.0), 1e-12);
}

// A rod on the inside of a hopper (a cone of slope tan(70 deg): its surface is inclined by
// beta = 20 deg), lying along a generatrix: it sticks for mu > tan(beta) and slides down the
// generatrix for mu < tan(beta) with a = g (sin(beta) - mu cos(beta)), tolerance 1%.
TEST(Walls, RodOnAHopperWallSticksOrSlidesAlongTheGeneratrix) {
  const double g = 1e-3, beta = 20.0 * kPi / 180.0, slope = std::tan(kPi / 2 - beta);
  const double R0 = 1.0;  // radius at z = 0 (the hopper's outlet, z_lo = 0)
  // The generatrix in the x-z plane at x > 0: points (R0 + slope z, z). The inward normal there
  // is (-cos a, 0, sin a) with cos a = sin(beta), sin a = cos(beta).
  const Vec3 n{-std::sin(beta), 0, std::cos(beta)}, up{std::cos(beta), 0, std::sin(beta)};
  auto make = [&](double mu) {
    State st = open_box(5.0);
    const double zc = 60.0, xs = R0 + slope * zc;  // the surface point below the rod's centre
    const double delta = g * std::cos(beta) / 2.0;
    st.add_rod(0, Vec3{xs, 0, zc} + (0.5 - delta) * n, quat_from_axis(up));
    ForceField ff;
    Wall h = cone(1, {0, 0, 0}, R0, slope, mu);
    h.z_lo = 0.0;
    ff.walls.push_back(h);
    ff.gravity = {0, 0, -g};
    return Simulation(st, ff, EngineOptions{});
  };
  {
    Simulation sim = make(0.5);
    sim.run(30000);
    EXPECT_LT(norm(sim.state().vel[0]), 1e-8);
    EXPECT_NEAR(load_of(sim.thermo(), 1).force.z, -g, 1e-9);
  }
  {
    const double mu = 0.2;
    Simulation sim = make(mu);
    sim.run(5000);
    const Vec3 v0 = sim.state().vel[0];
    const double t0 = sim.state().time;
    sim.run(10000);
    const Vec3 dv = sim.state().vel[0] - v0;
    const double expect = g * (std::sin(beta) - mu * std::cos(beta));
    EXPECT_NEAR(norm(dv) / (sim.state().time - t0), expect, 0.01 * expect);
    EXPECT_NEAR(dot(dv / norm(dv), up), -1.0, 1e-6);  // down the generatrix
  }
}

// ----- bitwise guarantees with walls -----------------------------------------------------------

namespace {
/// 400 rods (l = 3) on a lattice inside a cylinder of radius 5.5 standing on the floor (20 per
/// layer, 20 layers, slightly tilted), thrown outwards and falling: many rod, floor and tube
/// contacts with loaded springs. The tube rises slowly from t = 2.
struct TubePile {
  State st;
  ForceField ff;
};
TubePile tube_pile() {
  TubePile p;
  p.st = open_box(3.0, 100.0);
  std::int64_t id = 0;
  for (int layer = 0; layer < 20; ++layer)
    for (int ix = -3; ix <= 3; ++ix)
      for (int iy = -3; iy <= 3; ++iy) {
        const double x = 1.6 * ix, y = 1.6 * iy;
        if (x * x + y * y > 16.0) continue;
        const double a = static_cast<double>(id);
        const Vec3 axis{0.1 * std::cos(a), 0.1 * std::sin(a), 1.0};
        p.st.add_rod(id, Vec3{7.0 + x, 7.0 + y, 2.6 + 4.2 * layer}, quat_from_axis(axis / norm(axis)));
        p.st.vel.back() = Vec3{0.3 * std::cos(2.0 * a), 0.3 * std::sin(2.0 * a), -0.05};
        ++id;
      }
  p.ff.pair.mu = 0.5;
  p.ff.floor_enabled = true;
  p.ff.floor_z = lowest_surface_z(p.st);
  Wall tube = cone(3, {7.0, 7.0, 0.0}, 5.5, 0.0, 0.3);
  tube.z_lo = p.ff.floor_z;
  tube.velocity = {0, 0, 0.002};
  tube.move_start = 2.0;
  p.ff.walls.push_back(tube);
  p.ff.gravity = {0, 0, -0.05};
  return p;
}
}  // namespace

// Wall springs live in the internal order: with a fine and a coarse skin, 1 and 2 threads, and a
// checkpoint and restore half-way (wall ids and histories in the file), the trajectory, the wall
// contacts and their springs are the same bit for bit.
TEST(Walls, WallSpringsAreBitwiseIndependentOfThreadsSkinAndRestores) {
  const TubePile p = tube_pile();
  EngineOptions fine, coarse;
  fine.threads = 1;
  fine.skin = 0.05;
  coarse.threads = 2;
  coarse.skin = 1.0;
  ASSERT_GT(p.st.size(), 256u);  // above the engine's threshold for running in parallel
  const EngineOptions f2 = fine, c2 = coarse;
  Simulation s1(p.st, p.ff, f2), s2(p.st, p.ff, c2);
  s1.run(1600);
  s2.run(800);
  const CheckpointData ck = io::decode_checkpoint(io::encode_checkpoint(s2.checkpoint()), "mem");
  Simulation s3(p.st, p.ff, c2);
  s3.restore(ck);
  s2.run(800);
  s3.run(800);
  int tube = 0;
  for (const FloorHistory& h : ck.floor_history) tube += h.wall == 3 ? 1 : 0;
  EXPECT_GT(tube, 5);
  const ContactList c1 = s1.contacts();
  for (const Simulation* s : {&s2, &s3}) {
    for (std::size_t i = 0; i < p.st.size(); ++i) {
      ASSERT_EQ(s1.state().pos[i], s->state().pos[i]) << i;
      ASSERT_EQ(s1.state().angmom[i], s->state().angmom[i]) << i;
    }
    const ContactList c = s->contacts();
    ASSERT_EQ(c1.size(), c.size());
    for (std::size_t k = 0; k < c.size(); ++k) {
      EXPECT_EQ(c1[k].id_j, c[k].id_j) << k;
      EXPECT_EQ(c1[k].cap, c[k].cap) << k;
      EXPECT_EQ(c1[k].xi, c[k].xi) << k;
    }
    EXPECT_EQ(s1.thermo().elastic, s->thermo().elastic);
    EXPECT_EQ(load_of(s1.thermo(), 3).force, load_of(s->thermo(), 3).force);
  }
}

// Removing a wall (a force field without it) forgets its contacts; adding it back starts afresh.
// A checkpoint of version 1 (whose FHIS entries held 0 where the wall id now is) reads as floor
// contacts.
TEST(Walls, RemovedWallsForgetTheirContactsAndOldCheckpointsMeanTheFloor) {
  const TubePile p = tube_pile();
  Simulation sim(p.st, p.ff, EngineOptions{});
  sim.run(800);
  ASSERT_GT(load_of(sim.thermo(), 3).contacts, 0);
  const std::int64_t floor_before = sim.thermo().floor_contacts;
  ForceField no_tube = p.ff;
  no_tube.walls.clear();
  sim.set_force_field(no_tube);
  EXPECT_EQ(sim.thermo().walls.size(), 1u);
  EXPECT_EQ(sim.thermo().floor_contacts, floor_before);  // the floor keeps its springs
  sim.set_force_field(p.ff);
  EXPECT_EQ(load_of(sim.thermo(), 3).contacts, 0);

  std::vector<std::uint8_t> bytes = io::encode_checkpoint(sim.checkpoint());
  ASSERT_EQ(bytes[12], 2u);  // the version this build writes
  bytes[12] = 1;
  const std::uint32_t crc = static_cast<std::uint32_t>(crc32_z(crc32_z(0L, Z_NULL, 0), bytes.data(), 40));
  std::memcpy(bytes.data() + 40, &crc, 4);
  const CheckpointData v1 = io::decode_checkpoint(bytes, "v1");
  ASSERT_FALSE(v1.floor_history.empty());
  for (const FloorHistory& h : v1.floor_history) EXPECT_EQ(h.wall, 0);
}

// The walls' VTK polygons: a plane's patch lies in the plane, a cylinder's band at its radius
// around its axis, moved by the wall's shift at that time.
TEST(WallGeometry, VtkPolygonsLieOnTheWalls) {
  Box box;
  box.lo = {0, 0, 0};
  box.hi = {20, 20, 30};
  Wall p = plane(1, {0, 0, 2}, {0, 1, 1}, 0.1);
  Wall t = cone(2, {10, 10, 0}, 6.0, 0.0, 0.1);
  t.z_lo = 0.0;
  t.velocity = {0, 0, 0.5};
  t.move_start = 0.0;
  const std::string x = io::format_walls_vtp({p, t}, box, 4.0);
  EXPECT_NE(x.find("NumberOfPoints=\"100\""), std::string::npos);  // 4 + 48 x 2
  EXPECT_NE(x.find("NumberOfPolys=\"49\""), std::string::npos);
  // The points, in order: the plane's 4, then the band's (bottom, top) pairs.
  const std::size_t a = x.find("Name=\"Points\"");
  std::istringstream in(x.substr(x.find('>', a) + 1));
  for (int k = 0; k < 100; ++k) {
    Vec3 q;
    in >> q.x >> q.y >> q.z;
    if (k < 4) {
      EXPECT_NEAR(dot(q - p.origin, p.normal), 0.0, 1e-12) << k;
    } else {
      EXPECT_NEAR(std::hypot(q.x - 10.0, q.y - 10.0), 6.0, 1e-12) << k;
      EXPECT_NEAR(q.z, (k % 2 == 0 ? 0.0 : 30.0) + 2.0, 1e-12) << k;  // shifted by 0.5 x 4
    }
  }
}

// A rectangle (a finite plate, two-sided): over its face the gap is |(x - o).n| with the normal
// towards the site's side; beyond an edge the distance to that edge, beyond a corner to the corner,
// with the normal from that point to the site.
TEST(WallGeometry, RectangleFaceEdgeAndCorner) {
  Wall w;
  w.shape = WallShape::rect;
  w.origin = {1, 2, 3};
  w.normal = {0, 0, 1};
  w.edge_u = {1, 0, 0};
  w.half_u = 2.0;
  w.half_v = 1.0;
  const WallGap above = wall_gap(w, Vec3{}, Vec3{2.5, 2.5, 3.3}, 0.5);
  EXPECT_TRUE(above.touching);
  EXPECT_NEAR(above.gap, 0.3, 1e-15);
  EXPECT_EQ(above.n, (Vec3{0, 0, 1}));
  const WallGap below = wall_gap(w, Vec3{}, Vec3{0.0, 1.5, 2.6}, 0.5);  // from behind: pushed back
  EXPECT_NEAR(below.gap, 0.4, 1e-15);
  EXPECT_EQ(below.n, (Vec3{0, 0, -1}));
  const WallGap edge = wall_gap(w, Vec3{}, Vec3{3.3, 2.0, 3.4}, 0.6);  // beyond the +u edge (x = 3)
  EXPECT_TRUE(edge.touching);
  EXPECT_NEAR(edge.gap, 0.5, 1e-15);
  EXPECT_NEAR(edge.n.x, 0.6, 1e-15);
  EXPECT_NEAR(edge.n.z, 0.8, 1e-15);
  const WallGap corner = wall_gap(w, Vec3{}, Vec3{3.0 + 0.2, 3.0 + 0.2, 3.0 + 0.1}, 0.5);  // corner (3, 3, 3)
  EXPECT_NEAR(corner.gap, 0.3, 1e-15);
  EXPECT_NEAR(corner.n.y, 2.0 / 3.0, 1e-15);
  EXPECT_FALSE(wall_gap(w, Vec3{}, Vec3{4.0, 2.0, 3.0}, 0.5).touching);  // off the side, level with it
}

// A sphere resting on a horizontal plate carries its weight to it (1e-9), and one placed beyond
// the plate's edge falls past it untouched.
TEST(Walls, SphereRestsOnAPlateAndFallsPastItsEdge) {
  const double g = 1e-3;
  Wall plate;
  plate.id = 1;
  plate.name = "plate";
  plate.shape = WallShape::rect;
  plate.origin = {0, 0, 0};
  plate.half_u = plate.half_v = 2.0;
  plate.law.mu = 0.5;
  ForceField ff;
  ff.walls.push_back(plate);
  ff.gravity = {0, 0, -g};
  State on = open_box(0.0);
  on.add_rod(0, {1.0, -1.0, 0.5 - g}, Quat{});
  Simulation a(on, ff, EngineOptions{});
  a.run(20000);
  EXPECT_LT(norm(a.state().vel[0]), 1e-8);
  EXPECT_NEAR(load_of(a.thermo(), 1).force.z, -g, 1e-9);
  State off = open_box(0.0);
  off.add_rod(0, {2.6, 0.0, 0.5}, Quat{});  // its centre 0.6 beyond the edge: no contact
  Simulation b(off, ff, EngineOptions{});
  b.run(2000);
  EXPECT_EQ(load_of(b.thermo(), 1).contacts, 0);
  EXPECT_NEAR(b.state().vel[0].z, -g * b.state().time, 1e-12);
}

// ----- a plate's edges against the backbone (rect_edge_site) ----------------------------------

namespace {

Wall plate_wall(double half_u, double half_v, double mu) {
  Wall p;
  p.id = 1;
  p.name = "plate";
  p.shape = WallShape::rect;
  p.half_u = half_u;
  p.half_v = half_v;
  p.law.mu = mu;
  return p;
}

/// A rod lying along x (R(q) e_z = e_x).
Quat along_x() { return quat_from_rotation_vector(Vec3{0, kPi / 2, 0}); }

}  // namespace

// A rod of l = 10 across a 4 x 4 plate, both caps beyond it, rests on the two edges it crosses:
// the edge sites hold the weight (1e-9, at rest), each its share by the lever rule, at the
// backbone's points over the edges; a checkpoint carries their springs bitwise.
TEST(Walls, RodAcrossASmallPlateRestsOnItsEdges) {
  const double g = 1e-3;
  ForceField ff;
  ff.walls.push_back(plate_wall(2.0, 2.0, 0.5));
  ff.gravity = {0, 0, -g};
  State st = open_box(10.0);
  st.add_rod(0, {0.3, 0.1, 0.5 - 2 * g}, along_x());
  Simulation a(st, ff, EngineOptions{});
  a.run(20000);
  EXPECT_LT(norm(a.state().vel[0]), 1e-8);
  EXPECT_NEAR(load_of(a.thermo(), 1).force.z, -g, 1e-9);
  const ContactList c = a.contacts();
  ASSERT_EQ(c.size(), 2u);
  for (const ContactRecord& r : c) {
    EXPECT_FALSE(r.end_i);
    EXPECT_TRUE(r.cap == 3 || r.cap == 5) << r.cap;  // the edges at u = +a (site 2 + 1) and u = -a (2 + 3)
    EXPECT_NEAR(std::fabs(r.point.x), 2.0, 1e-6);
    EXPECT_NEAR(r.s_i, r.point.x - a.state().pos[0].x, 1e-4);  // (the rod tilts by its unequal overlaps)
    // The lever rule about the other edge: the edge at x = +-2 carries g (2 +- x_c) / 4.
    const double xc = a.state().pos[0].x, side = r.point.x > 0 ? 1.0 : -1.0;
    EXPECT_NEAR(r.fn.z, g * (2.0 + side * xc) / 4.0, 1e-9);
  }
  EXPECT_NEAR(a.state().pos[0].x, 0.3, 1e-3);
  // Continue bitwise across a checkpoint.
  const CheckpointData ck = io::decode_checkpoint(io::encode_checkpoint(a.checkpoint()), "mem");
  int edge_histories = 0;
  for (const FloorHistory& h : ck.floor_history) edge_histories += h.cap >= kCapSites ? 1 : 0;
  EXPECT_EQ(edge_histories, 2);
  Simulation b(st, ff, EngineOptions{});
  b.restore(ck);
  a.run(500);
  b.run(500);
  EXPECT_EQ(a.state().pos[0], b.state().pos[0]);
  EXPECT_EQ(a.state().angmom[0], b.state().angmom[0]);
}

// A rod with one cap on a plate and its middle over the plate's edge: with its centre 1 d inside
// the edge it rests on the cap and the edge, which share the weight by the lever rule (cap at
// x = 4 and edge at x = 10, centre at 9: 1/6 and 5/6); with its centre 1 d beyond the edge it tips
// over the edge and falls off.
TEST(Walls, RodOverAPlatesEdgeRestsOrTipsByWhereItsCentreIs) {
  const double g = 1e-3;
  ForceField ff;
  ff.walls.push_back(plate_wall(10.0, 2.0, 0.5));
  ff.gravity = {0, 0, -g};
  State in = open_box(10.0);
  in.add_rod(0, {9.0, 0.0, 0.5 - 2 * g}, along_x());
  Simulation a(in, ff, EngineOptions{});
  a.run(30000);
  EXPECT_LT(norm(a.state().vel[0]), 1e-8);
  const ContactList c = a.contacts();
  ASSERT_EQ(c.size(), 2u);
  double f_cap = 0, f_edge = 0;
  for (const ContactRecord& r : c) (r.end_i ? f_cap : f_edge) += r.fn.z;
  EXPECT_NEAR(f_cap, g / 6.0, 1e-8);
  EXPECT_NEAR(f_edge, 5.0 * g / 6.0, 1e-8);
  State out = open_box(10.0);
  out.add_rod(0, {11.0, 0.0, 0.5 - 2 * g}, along_x());
  Simulation b(out, ff, EngineOptions{});
  b.run(60000);
  EXPECT_LT(b.state().pos[0].z, -2.0);  // off the plate: below it
  EXPECT_EQ(load_of(b.thermo(), 1).contacts, 0);
}

// A level rod passing outside a plate's corner touches the corner alone, once: the corner
// belongs to the edge that starts there (sites 2-5 for the corners (-a,-b), (a,-b), (a,b),
// (-a,b)), at the gap sqrt(2 c^2 + z^2) from the corner and with the normal from it.
TEST(WallGeometry, ACornerIsTouchedOnceByTheEdgeThatStartsThere) {
  ForceField ff;
  ff.walls.push_back(plate_wall(2.0, 1.5, 0.5));
  const double c = 0.3 / std::sqrt(2.0), z = 0.3, gap = std::sqrt(2 * c * c + z * z);
  const double sx[4] = {-1, 1, 1, -1}, sy[4] = {-1, -1, 1, 1};
  for (int k = 0; k < 4; ++k) {
    State st = open_box(8.0);
    // The backbone across the corner's outside quadrant, normal to the diagonal through it.
    const Vec3 corner{2.0 * sx[k], 1.5 * sy[k], 0.0};
    const Vec3 centre = corner + Vec3{c * sx[k], c * sy[k], z};
    const Vec3 axis = Vec3{sx[k], -sy[k], 0} / std::sqrt(2.0);
    st.add_rod(0, centre, quat_from_rotation_vector(cross(Vec3{0, 0, 1}, axis) * (kPi / 2)));
    ASSERT_NEAR(dot(st.axis(0), axis), 1.0, 1e-12);
    Simulation s(st, ff, EngineOptions{});
    const ContactList cs = s.contacts();
    ASSERT_EQ(cs.size(), 1u) << "corner " << k;
    EXPECT_EQ(cs[0].cap, kCapSites + k);
    EXPECT_FALSE(cs[0].end_i);
    EXPECT_NEAR(cs[0].s_i, 0.0, 1e-12);
    EXPECT_NEAR(cs[0].overlap, 0.5 - gap, 1e-12);
    const Vec3 n = (centre - corner) / gap;
    EXPECT_NEAR(norm(cs[0].normal - n), 0.0, 1e-12);
  }
}

// ----- the rims of cylinders and cones of finite extent (cone_rim_site) ------------------------

namespace {

/// A vertical cylinder of radius r about the z axis, spanning [z_lo, z_hi] at rest.
Wall tube_wall(double r, double z_lo, double z_hi, double mu) {
  Wall w = cone(2, Vec3{0, 0, 0}, r, 0.0, mu);
  w.z_lo = z_lo;
  w.z_hi = z_hi;
  return w;
}

}  // namespace

// A level rod passing radially under a tube's lower rim (R = 5 at z = 10), 0.3 below it, its caps
// inside the tube's radius and outside it, both below the extent: one contact, at the backbone's
// point under the rim (rho = R, s = R - x_c), gap 0.3, normal straight down; one whose upper cap
// is 0.3 below the rim touches it at that end; one 0.6 below touches nothing.
TEST(WallGeometry, RimsTouchABackboneBetweenItsEndsOrACapBeyondTheExtent) {
  ForceField ff;
  ff.walls.push_back(tube_wall(5.0, 10.0, 30.0, 0.5));
  State across = open_box(6.0);
  across.add_rod(0, {4.0, 0.0, 9.7}, along_x());
  const ContactList c = Simulation(across, ff, EngineOptions{}).contacts();
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].cap, kCapSites + 1);  // the lower rim, past the point nearest the axis (s_v = -2)
  EXPECT_FALSE(c[0].end_i);
  EXPECT_NEAR(c[0].s_i, 1.0, 1e-8);
  EXPECT_NEAR(c[0].overlap, 0.5 - 0.3, 1e-12);
  EXPECT_NEAR(c[0].normal.z, -1.0, 1e-12);
  State below = open_box(4.0);
  below.add_rod(0, {5.0, 0.0, 10.0 - 0.3 - 2.0}, Quat{});  // vertical, upper cap at rho = R
  const ContactList e = Simulation(below, ff, EngineOptions{}).contacts();
  ASSERT_EQ(e.size(), 1u);
  EXPECT_TRUE(e[0].end_i);
  EXPECT_NEAR(e[0].s_i, 2.0, 1e-12);
  EXPECT_NEAR(e[0].overlap, 0.2, 1e-12);
  State far = open_box(6.0);
  far.add_rod(0, {4.0, 0.0, 9.4}, along_x());
  EXPECT_TRUE(Simulation(far, ff, EngineOptions{}).contacts().empty());
  // Within the extent the surface is the caps' site, not the rim: a vertical rod 0.3 inside the
  // wall with its lower cap 0.2 above the rim touches the wall at its two caps only.
  State above = open_box(4.0);
  above.add_rod(0, {4.7, 0.0, 10.2 + 2.0}, Quat{});
  const ContactList a = Simulation(above, ff, EngineOptions{}).contacts();
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0].cap + a[1].cap, 1);
}

// A rod of l = 10 lying across the mouth of a tube (R = 3, top rim at z = 10) through its axis
// rests on the rim at its two crossings, each carrying half the weight (1e-9 at rest).
TEST(Walls, RodAcrossATubesMouthRestsOnTheRim) {
  const double g = 1e-3;
  ForceField ff;
  ff.walls.push_back(tube_wall(3.0, 0.0, 10.0, 0.5));
  ff.gravity = {0, 0, -g};
  State st = open_box(10.0);
  st.add_rod(0, {0.0, 0.0, 10.0 + 0.5 - 2 * g}, along_x());
  Simulation s(st, ff, EngineOptions{});
  s.run(20000);
  EXPECT_LT(norm(s.state().vel[0]), 1e-8);
  EXPECT_NEAR(load_of(s.thermo(), 2).force.z, -g, 1e-9);
  const ContactList c = s.contacts();
  ASSERT_EQ(c.size(), 2u);
  for (const ContactRecord& r : c) {
    EXPECT_TRUE(r.cap == kCapSites + 2 || r.cap == kCapSites + 3);  // the rim at z_hi, either side
    EXPECT_NEAR(std::fabs(r.s_i), 3.0, 1e-4);
    EXPECT_NEAR(r.fn.z, 0.5 * g, 1e-9);
  }
}

// A cylinder is a thin wall, touched from outside too: a sphere outside a tube of R = 5, pulled
// towards its axis by a sideways gravity, rests against the outer surface, the wall carrying its
// weight (1e-9) at rho = R + d/2 - g/k_n; a rod lying outside, its caps 0.3 from the surface,
// is pushed outwards (before, a cap outside was thrown in with an overlap of 0.8 d).
TEST(Walls, ACylinderIsTouchedFromOutsideAsAThinWall) {
  const double g = 1e-3;
  ForceField ff;
  ff.walls.push_back(cone(2, Vec3{0, 0, 0}, 5.0, 0.0, 0.5));
  ff.gravity = {-g, 0, 0};
  State st = open_box(0.0);
  st.add_rod(0, {5.0 + 0.5 - g, 0.0, 3.0}, Quat{});
  Simulation s(st, ff, EngineOptions{});
  s.run(20000);
  EXPECT_LT(norm(s.state().vel[0]), 1e-8);
  EXPECT_NEAR(load_of(s.thermo(), 2).force.x, -g, 1e-9);
  EXPECT_NEAR(s.state().pos[0].x, 5.5 - g, 1e-6);
  const WallGap out = wall_gap(ff.walls[0], Vec3{}, Vec3{5.3, 0.0, 1.0}, 0.5);
  ASSERT_TRUE(out.touching);
  EXPECT_NEAR(out.gap, 0.3, 1e-15);
  EXPECT_EQ(out.n.x, 1.0);
  const WallGap in = wall_gap(ff.walls[0], Vec3{}, Vec3{4.7, 0.0, 1.0}, 0.5);
  EXPECT_NEAR(in.gap, 0.3, 1e-15);
  EXPECT_EQ(in.n.x, -1.0);
}
