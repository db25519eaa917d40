// Whole-engine tests of issue 2 against analytic results (laws, conservation, floor, inputs).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <set>

#include "engine/simulation.hpp"
#include "protocol/generate.hpp"
#include "test_helpers.hpp"

using namespace rodpile;
using rodpile::testing::open_box_state;

namespace {

ForceField frictionless_undamped() {
  ForceField ff;
  ff.pair = ContactParams{1.0, 0.0, 0.0, 0.0, 0.0, 0.0, true};
  return ff;
}

double total_energy(const Simulation& s) {
  const Thermo t = s.thermo();
  return t.ke_trans + t.ke_rot + t.elastic;
}

Vec3 total_momentum(const State& st) {
  Vec3 p;
  for (const auto& v : st.vel) p += st.shape.mass * v;
  return p;
}

Vec3 total_angmom(const State& st) {
  Vec3 L;
  for (std::size_t i = 0; i < st.size(); ++i) L += st.shape.mass * cross(st.pos[i], st.vel[i]) + st.angmom[i];
  return L;
}

// Largest energy drift over a frictionless undamped oblique rod-rod collision. The error is
// averaged over a few starting heights so that where the contact onset falls between two steps
// (the Hookean force has a kink at delta = 0) does not blur the dt^2 scaling.
double collision_energy_error(double dt) {
  double sum = 0;
  for (int k = 0; k < 6; ++k) {
    State st = open_box_state(4.0);
    st.add_rod(0, {0, 0, 0}, quat_from_axis(Vec3{1, 0, 0}));
    st.add_rod(1, {0.7, 0.3, 3.0 + 0.0137 * k}, quat_from_axis(Vec3{0, 0.6, 0.8}));
    st.vel[1] = {0, 0, -0.2};
    st.angmom[1] = st.angmom_from_omega(1, Vec3{0.01, 0.02, 0});
    EngineOptions opt;
    opt.dt = dt;
    Simulation sim(st, frictionless_undamped(), opt);
    const double e0 = total_energy(sim);
    double err = 0;
    const int n = static_cast<int>(std::lround(20.0 / dt));
    for (int s = 0; s < n; ++s) {
      sim.step();
      err = std::max(err, std::fabs(total_energy(sim) - e0));
    }
    EXPECT_LT(sim.state().vel[0].z, -1e-3) << "the rods must actually collide";
    sum += err / e0;
  }
  return sum / 6.0;
}

}  // namespace

// Frictionless, undamped: velocity Verlet conserves energy to O(dt^2); halving dt divides the
// largest energy error by 4 (accept 3.5..4.5), and momentum is conserved to round-off (1e-15).
TEST(Dynamics, EnergyErrorIsSecondOrderAndMomentumExact) {
  const double e1 = collision_energy_error(0.01);
  const double e2 = collision_energy_error(0.005);
  const double e3 = collision_energy_error(0.0025);
  EXPECT_LT(e1, 1e-3);
  EXPECT_NEAR(e1 / e2, 4.0, 0.5) << e1 << " " << e2;
  EXPECT_NEAR(e2 / e3, 4.0, 0.5) << e2 << " " << e3;
}

TEST(Dynamics, MomentumConservedToRoundOff) {
  State st = open_box_state(4.0);
  st.add_rod(0, {0, 0, 0}, quat_from_axis(Vec3{1, 0, 0}));
  st.add_rod(1, {0.7, 0.3, 1.6}, quat_from_axis(Vec3{0, 0.6, 0.8}));
  st.vel[1] = {0.05, 0, -0.2};
  ForceField ff;  // friction and damping on: momentum must still be exact (pairwise forces)
  ff.pair.mu = 0.5;
  Simulation sim(st, ff, EngineOptions{});
  const Vec3 p0 = total_momentum(sim.state());
  sim.run(2000);
  const Vec3 p1 = total_momentum(sim.state());
  EXPECT_NEAR(p1.x, p0.x, 1e-15);
  EXPECT_NEAR(p1.y, p0.y, 1e-15);
  EXPECT_NEAR(p1.z, p0.z, 1e-15);
}

// Head-on sphere collision with a linear spring-dashpot, no clipping: restitution
// e = exp(-pi z / sqrt(1 - z^2)), z = c / (2 sqrt(k m_eff)), m_eff = m/2 (two unit masses).
// c = 0.5 gives z = 0.35355, e = 0.30496. Tolerance 1e-3 relative at dt = 1e-3.
TEST(Dynamics, DampedHeadOnRestitution) {
  State st = open_box_state(0.0);
  st.add_rod(0, {-0.6, 0, 0}, Quat{});
  st.add_rod(1, {0.6, 0, 0}, Quat{});
  st.vel[0] = {0.1, 0, 0};
  st.vel[1] = {-0.1, 0, 0};
  ForceField ff;
  ff.pair = ContactParams{1.0, 0.0, 0.5, 0.0, 0.0, 0.0, false};
  EngineOptions opt;
  opt.dt = 1e-3;
  Simulation sim(st, ff, opt);
  sim.run(20000);
  const double z = 0.5 / (2.0 * std::sqrt(0.5));
  const double e = std::exp(-std::numbers::pi * z / std::sqrt(1 - z * z));
  const double vrel = sim.state().vel[1].x - sim.state().vel[0].x;
  EXPECT_NEAR(vrel / 0.2, e, 1e-3 * e);
}

// With clipping (no attraction) Schwager-Poeschel: for the seed's floor, c = 2, k = m = 1 (z = 1)
// a sphere bounces with e = exp(-2) = 0.1353 (physics-reference §5 table). Tolerance 2e-3.
TEST(Dynamics, FloorBounceClippedRestitution) {
  State st = open_box_state(0.0);
  st.add_rod(0, {0, 0, 0.6}, Quat{});
  st.vel[0] = {0, 0, -0.1};
  ForceField ff;
  ff.floor_enabled = true;
  ff.floor_z = 0.0;
  ff.floor.kt = 0;
  ff.floor.gamma = 0;
  EngineOptions opt;
  opt.dt = 1e-4;
  Simulation sim(st, ff, opt);
  sim.run(100000);
  EXPECT_NEAR(sim.state().vel[0].z / 0.1, std::exp(-2.0), 2e-3);
}

// Oblique rod-rod collision with friction, damping, no rolling torque, no floor: total angular
// momentum sum(x × m v) + L_spin is conserved to round-off (forces act at one point on both).
TEST(Dynamics, AngularMomentumConservedInObliqueCollision) {
  State st = open_box_state(6.0);
  st.add_rod(0, {0, 0, 0}, quat_from_axis(Vec3{1, 0, 0}));
  st.add_rod(1, {1.5, 0.4, 1.3}, quat_from_axis(Vec3{0.3, 0.8, 0.52} / norm(Vec3{0.3, 0.8, 0.52})));
  st.vel[1] = {-0.05, 0.02, -0.15};
  st.angmom[1] = st.angmom_from_omega(1, Vec3{0.0, 0.05, 0.01});
  ForceField ff;
  ff.pair.mu = 0.3;
  ff.pair.gamma = 0.0;
  Simulation sim(st, ff, EngineOptions{});
  const Vec3 L0 = total_angmom(sim.state());
  sim.run(3000);
  EXPECT_GT(norm(sim.state().vel[0]), 1e-3);
  const Vec3 L1 = total_angmom(sim.state());
  EXPECT_NEAR(L1.x, L0.x, 1e-12);
  EXPECT_NEAR(L1.y, L0.y, 1e-12);
  EXPECT_NEAR(L1.z, L0.z, 1e-12);
}

// Torque-free axisymmetric top: the spin w.u = (L.u)/I_par is constant, and the axis precesses
// about the fixed L at the rate |L|/I_perp (checked after t = 100 to 1e-9).
TEST(Dynamics, TorqueFreeTopPrecesses) {
  State st = open_box_state(10.0);
  const Vec3 u0 = Vec3{1, 0, 0.3} / norm(Vec3{1, 0, 0.3});
  st.add_rod(0, {0, 0, 0}, quat_from_axis(u0));
  st.angmom[0] = st.angmom_from_omega(0, Vec3{0.02, 0.05, 0.4});
  Simulation sim(st, ForceField{}, EngineOptions{});
  const Vec3 L = sim.state().angmom[0];
  const double spin0 = dot(sim.state().omega(0), u0);
  sim.run(10000);
  const State& s = sim.state();
  EXPECT_NEAR(dot(s.omega(0), s.axis(0)), spin0, 1e-12);
  const double angle = norm(L) / s.shape.inertia_perp * s.time;
  const Vec3 expect = rotate(quat_from_rotation_vector(angle * L / norm(L)), u0);
  EXPECT_NEAR(s.axis(0).x, expect.x, 1e-9);
  EXPECT_NEAR(s.axis(0).y, expect.y, 1e-9);
  EXPECT_NEAR(s.axis(0).z, expect.z, 1e-9);
}

namespace {
// Flat rod (axis along x) on a floor, gravity tilted by theta in the x-z plane.
Simulation incline(double theta, double mu_w) {
  State st = open_box_state(5.0, 1000.0);
  st.add_rod(0, {0, 0, 0.5 - 1e-3 * std::cos(theta) / 2.0}, quat_from_axis(Vec3{1, 0, 0}));
  ForceField ff;
  ff.floor_enabled = true;
  ff.floor.mu = mu_w;
  const double g = 1e-3;
  ff.gravity = {g * std::sin(theta), 0, -g * std::cos(theta)};
  return Simulation(st, ff, EngineOptions{});
}
}  // namespace

// Incline: a flat rod sticks for tan(theta) < mu_W (only elastic creep, v -> 0) and slides for
// tan(theta) > mu_W with a = g (sin(theta) - mu_W cos(theta)), tolerance 1%.
TEST(Dynamics, InclineSticksBelowAndSlidesAbove) {
  const double mu = 0.3, g = 1e-3;
  {
    Simulation sim = incline(std::atan(0.8 * mu), mu);
    sim.run(20000);
    EXPECT_LT(norm(sim.state().vel[0]), 1e-8);
  }
  {
    const double theta = std::atan(2.0 * mu);
    Simulation sim = incline(theta, mu);
    sim.run(5000);  // let the floor springs load
    const double v0 = sim.state().vel[0].x, t0 = sim.state().time;
    sim.run(10000);
    const double a = (sim.state().vel[0].x - v0) / (sim.state().time - t0);
    const double expect = g * (std::sin(theta) - mu * std::cos(theta));
    EXPECT_NEAR(a, expect, 0.01 * expect);
  }
}

// A rod resting flat on the floor: the floor normal forces add up to m g within 1e-6 relative.
TEST(Dynamics, FlatRodFloorCarriesWeight) {
  State st = open_box_state(10.0);
  st.add_rod(0, {0, 0, 0.52}, quat_from_axis(Vec3{1, 0, 0}));
  ForceField ff;
  ff.floor_enabled = true;
  ff.gravity = {0, 0, -1e-3};
  Simulation sim(st, ff, EngineOptions{});
  sim.run(20000);
  double fz = 0;
  int n = 0;
  for (const ContactRecord& c : sim.contacts())
    if (c.id_j < 0) {
      fz += c.fn.z;
      ++n;
    }
  EXPECT_EQ(n, 2);
  EXPECT_NEAR(fz, 1e-3, 1e-9);
}

// Tangential history survives neighbour rebuilds. Rod 1 rests crosswise on rod 0, which sticks to
// the floor; gravity is tilted by theta, so at rest the rod-rod spring carries the tangential
// weight of rod 1: k_t |xi| = m g sin(theta) (1% tolerance). Forcing ten neighbour rebuilds must
// leave the spring where it was (1e-4: the creep of 100 more steps).
TEST(Dynamics, HistorySurvivesNeighbourRebuilds) {
  State st = open_box_state(3.0, 200.0);
  st.add_rod(0, {0, 0, 0.499}, quat_from_axis(Vec3{1, 0, 0}));
  st.add_rod(1, {0, 0, 1.498}, quat_from_axis(Vec3{0, 1, 0}));
  ForceField ff;
  ff.pair.mu = 1.0;
  ff.floor_enabled = true;
  const double g = 1e-3, theta = 0.2;
  ff.gravity = {g * std::sin(theta), 0, -g * std::cos(theta)};
  Simulation sim(st, ff, EngineOptions{});
  sim.run(30000);
  auto pair_xi = [&sim]() {
    for (const ContactRecord& c : sim.contacts())
      if (c.id_j >= 0) return norm(c.xi);
    return -1.0;
  };
  const double kt = ff.pair.kt;
  EXPECT_NEAR(kt * pair_xi(), g * std::sin(theta), 0.01 * g * std::sin(theta));
  const double xi_before = pair_xi();
  const auto builds_before = sim.neighbors().stats().builds;
  for (int k = 0; k < 10; ++k) {
    sim.invalidate();
    sim.run(10);
  }
  EXPECT_GE(sim.neighbors().stats().builds, builds_before + 10);
  EXPECT_NEAR(pair_xi(), xi_before, 1e-4 * xi_before) << "the spring was lost on a rebuild";
}

namespace {
State random_periodic(int n, double length, double lbox, unsigned seed) {
  State st;
  st.shape = RodShape::uniform(1.0, length, 1.0);
  st.box.hi = {lbox, lbox, lbox};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0, 1);
  std::normal_distribution<double> G(0, 1);
  for (int i = 0; i < n; ++i) {
    Vec3 u{G(rng), G(rng), G(rng)};
    st.add_rod(i, {lbox * U(rng), lbox * U(rng), lbox * U(rng)}, quat_from_axis(u / norm(u)));
    st.vel.back() = {0.01 * G(rng), 0.01 * G(rng), 0.01 * G(rng)};
  }
  return st;
}

/// 400 random l = 3 rods in a periodic box of 14, relaxed by 300 FIRE steps (one thread).
State relaxed_packing(unsigned seed) {
  EngineOptions o;
  o.threads = 1;
  Simulation a(random_periodic(400, 3.0, 14.0, seed), ForceField{}, o);
  MinimizeParams mp;
  mp.max_steps = 300;
  a.minimize(mp);
  return a.state();
}

/// A relaxed packing squeezed by `factor` (positions and box): many small overlaps, i.e. lasting
/// contacts with springs, as in a pile.
State squeezed_packing(unsigned seed, double factor) {
  State s = relaxed_packing(seed);
  for (auto& x : s.pos) x = factor * x;
  s.box.hi = factor * s.box.hi;
  return s;
}

/// The same contacts, pair by pair, with bitwise equal springs.
void expect_same_contacts(const ContactList& a, const ContactList& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].id_i, b[k].id_i) << k;
    EXPECT_EQ(a[k].id_j, b[k].id_j) << k;
    EXPECT_EQ(a[k].xi, b[k].xi) << k;
  }
}
}  // namespace

// The force loop sums each rod's contacts in a fixed order, so 1 and 2 threads agree bitwise.
TEST(Dynamics, ThreadCountDoesNotChangeResults) {
  const State relaxed = relaxed_packing(7);
  const State& st = relaxed;
  EngineOptions o1, o2;
  o1.threads = 1;
  o2.threads = 2;
  Simulation s1(relaxed, ForceField{}, o1);
  s1.run(300);
  Simulation s2(relaxed, ForceField{}, o2);
  s2.run(300);
  for (std::size_t i = 0; i < st.size(); ++i) {
    ASSERT_EQ(s1.state().pos[i], s2.state().pos[i]) << i;
    ASSERT_EQ(s1.state().angmom[i], s2.state().angmom[i]) << i;
  }
}

// The engine holds its rod data in the neighbour list's spatial order, recomputed at every rebuild,
// and sums each rod's contacts in the order of the partners' state indices. A tiny skin (a rebuild
// and a new internal order almost every step) and a large one (many listed pairs, most of them
// skipped by the exact gap test) must then give bitwise the same trajectory, springs and thermo:
// listed pairs that do not touch contribute nothing, a skipped pair is one that cannot touch, and
// springs follow their rod pair through every reordering. (A skip margin of -0.02 d fails here.)
TEST(Dynamics, RebuildsAndInternalOrderDoNotChangeResults) {
  State relaxed = squeezed_packing(11, 0.97);
  EngineOptions o;
  o.threads = 1;
  for (auto& v : relaxed.vel) v = Vec3{0.02, -0.01, 0.015} + 0.5 * v;
  ForceField ff;
  ff.pair.mu = 0.5;
  EngineOptions fine = o, coarse = o;
  fine.skin = 0.02;
  coarse.skin = 1.0;
  Simulation s1(relaxed, ff, fine), s2(relaxed, ff, coarse);
  s1.run(400);
  s2.run(400);
  ASSERT_GT(s1.neighbors().stats().builds, 5 * s2.neighbors().stats().builds)
      << "the skins must differ in effect";
  for (std::size_t i = 0; i < relaxed.size(); ++i) {
    ASSERT_EQ(s1.state().pos[i], s2.state().pos[i]) << i;
    ASSERT_EQ(s1.state().angmom[i], s2.state().angmom[i]) << i;
  }
  const Thermo t1 = s1.thermo(), t2 = s2.thermo();
  EXPECT_GT(t1.contacts, 100);
  EXPECT_EQ(t1.contacts, t2.contacts);
  EXPECT_EQ(t1.elastic, t2.elastic);
  expect_same_contacts(s1.contacts(), s2.contacts());
}

// The same with the paper's floor under a loaded pile: the floor springs live in the internal
// order too and must follow their rods through every reordering (a fine and a coarse skin, 1 and 2
// threads), and through a checkpoint and restore half-way: the same trajectory, floor contacts,
// caps and springs, bit for bit. Gravity is tilted so that the floor springs carry load.
TEST(Dynamics, FloorSpringsFollowTheirRodsThroughRelayoutsAndRestores) {
  State pile = squeezed_packing(17, 0.97);
  pile.box.periodic[2] = false;
  for (auto& im : pile.image) im[2] = 0;
  for (auto& v : pile.vel) v = Vec3{0.02, -0.01, 0.0} + 0.5 * v;
  ForceField ff;
  ff.pair.mu = 0.5;
  ff.floor_enabled = true;
  ff.floor_z = lowest_surface_z(pile) + 0.8;  // the bottom layer rests in the floor
  ff.gravity = {2e-4, -1e-4, -1e-3};
  EngineOptions fine, coarse;
  fine.threads = 1;
  fine.skin = 0.02;
  coarse.threads = 2;
  coarse.skin = 1.0;
  Simulation s1(pile, ff, fine), s2(pile, ff, coarse);
  s1.run(400);
  s2.run(200);
  Simulation s3(pile, ff, coarse);  // s2's state at step 200, restored into a fresh engine
  s3.restore(s2.checkpoint());
  s2.run(200);
  s3.run(200);
  ASSERT_GT(s1.neighbors().stats().builds, 5 * s2.neighbors().stats().builds)
      << "the skins must differ in effect";
  const ContactList c1 = s1.contacts();
  int floor_contacts = 0;
  for (const ContactRecord& c : c1) floor_contacts += c.id_j < 0 ? 1 : 0;
  EXPECT_GE(floor_contacts, 8);
  for (const Simulation* s : {&s2, &s3}) {
    for (std::size_t i = 0; i < pile.size(); ++i) {
      ASSERT_EQ(s1.state().pos[i], s->state().pos[i]) << i;
      ASSERT_EQ(s1.state().angmom[i], s->state().angmom[i]) << i;
    }
    EXPECT_EQ(s1.thermo().floor_contacts, s->thermo().floor_contacts);
    EXPECT_EQ(s1.thermo().elastic, s->thermo().elastic);
    const ContactList c = s->contacts();
    expect_same_contacts(c1, c);
    for (std::size_t k = 0; k < c.size() && k < c1.size(); ++k) EXPECT_EQ(c1[k].cap, c[k].cap) << k;
  }
}

// The per-pair rebuild test (NeighborList::covers_moved): while three rods cross a loose pile of
// l = 10 rods (outer list on) at 0.15 d/tau, far past skin/2 between rebuilds, the list is kept
// only as long as no unlisted pair can touch. At every step the O(N^2) oracle's pairs closer than
// d (touching) must all be listed, for skin 0.4 d and for 0.02 d (a rebuild every few steps);
// the fast rods must have met new partners, the deferral must have happened and both checks
// (A: an unlisted partner near, B: the room beyond the outer list) must have refused it at
// times; and the two trajectories must be bitwise the same.
TEST(Dynamics, FastRodsDeferRebuildsWithoutMissingAContact) {
  EngineOptions o;
  o.threads = 1;
  o.dt = 0.02;
  // Box 26 >= 2 (l + d + skin + margin) = 25.2: the outer list (margin 3 skin) is on.
  Simulation relax(random_periodic(120, 10.0, 26.0, 5), ForceField{}, o);
  MinimizeParams mp;
  mp.max_steps = 300;
  relax.minimize(mp);
  State st = relax.state();
  for (auto& v : st.vel) v = 0.02 * v;
  for (auto& w : st.angmom) w = Vec3{};
  st.vel[0] = {0.15, 0.05, 0.0};
  st.vel[1] = {0.0, -0.15, 0.05};
  st.vel[2] = {0.05, 0.0, 0.15};
  ForceField ff;
  ff.pair.mu = 0.3;
  EngineOptions fine = o;
  fine.skin = 0.02;
  Simulation a(st, ff, o), b(st, ff, fine);
  const double d = st.shape.diameter;
  int touching = 0;
  // Contacts of the three fast rods that did not exist at the start: partners met on the way.
  const auto initial = brute_force_pairs(st, d);
  std::set<std::pair<std::int32_t, std::int32_t>> met;
  for (int s = 0; s < 1500; ++s) {
    for (Simulation* sim : {&a, &b}) {
      sim->run(1);
      const auto& listed = sim->neighbors().pairs();
      for (const auto& pr : brute_force_pairs(sim->state(), d)) {
        ++touching;
        if (pr.first <= 2 && !std::binary_search(initial.begin(), initial.end(), pr)) met.insert(pr);
        ASSERT_TRUE(std::binary_search(listed.begin(), listed.end(), pr))
            << "skin " << sim->neighbors().skin() << ", step " << s << ": touching pair (" << pr.first << ", "
            << pr.second << ") not listed";
      }
    }
  }
  const NeighborStats& ns = a.neighbors().stats();
  EXPECT_GT(ns.outer_margin, 0.0);
  EXPECT_GT(touching, 3000);
  EXPECT_GE(met.size(), 5u) << "the fast rods must meet new partners";
  EXPECT_GT(ns.deferred, 300) << "the fast rods must have been past skin/2 for most steps";
  EXPECT_GE(ns.refused_near, 2) << "check A (an unlisted partner close) must have forced rebuilds";
  EXPECT_GE(b.neighbors().stats().refused_far, 2) << "check B (the room of the outer list) too";
  for (std::size_t i = 0; i < st.size(); ++i) {
    ASSERT_EQ(a.state().pos[i], b.state().pos[i]) << i;
    ASSERT_EQ(a.state().angmom[i], b.state().angmom[i]) << i;
  }
  expect_same_contacts(a.contacts(), b.contacts());
}

// The gather: the force the engine applies to each rod is the sum of its contacts' forces, as
// listed independently by contacts() (which re-evaluates every contact from the state), also
// after contacts open and close (entries of opened contacts must not linger). Undamped law and
// no rolling friction, so the forces depend on positions and springs only; two threads, so the
// pair loop's writes into both rods' entries run concurrently. Tolerance 1e-12 k_n d: the
// re-evaluation projects an already tangential spring once more (round-off only).
TEST(Dynamics, ForceOnEachRodIsTheSumOfItsContacts) {
  State relaxed = squeezed_packing(13, 0.97);
  for (auto& v : relaxed.vel) v = Vec3{0.03, -0.02, 0.01} + v;
  ForceField ff;
  ff.pair.cn = ff.pair.ct = 0.0;
  ff.pair.gamma = 0.0;
  ff.pair.mu = 0.5;
  EngineOptions o;
  o.threads = 2;
  Simulation sim(relaxed, ff, o);
  std::map<std::int64_t, std::size_t> index;
  for (std::size_t i = 0; i < relaxed.size(); ++i) index[relaxed.id[i]] = i;
  std::set<std::pair<std::int64_t, std::int64_t>> before;
  int opened = 0;
  for (int chunk = 0; chunk < 8; ++chunk) {
    sim.run(25);
    const ContactList cl = sim.contacts();
    std::vector<Vec3> sum(relaxed.size());
    std::set<std::pair<std::int64_t, std::int64_t>> now;
    for (const ContactRecord& c : cl) {
      ASSERT_GE(c.id_j, 0);  // no floor here
      sum[index.at(c.id_i)] += c.fn + c.ft;
      sum[index.at(c.id_j)] -= c.fn + c.ft;
      now.insert({c.id_i, c.id_j});
    }
    for (const auto& pr : before) opened += now.count(pr) == 0 ? 1 : 0;
    before = now;
    EXPECT_GT(cl.size(), 100u);
    for (std::size_t i = 0; i < relaxed.size(); ++i)
      for (int k = 0; k < 3; ++k)
        ASSERT_NEAR(sim.forces()[i][k], sum[i][k], 1e-12)
            << "chunk " << chunk << " rod " << i << " axis " << k;
  }
  EXPECT_GT(opened, 10) << "contacts must open during the run for the test to mean something";
}

// A blow-up restores the backup taken every backup_interval steps, including the pair springs and
// the internal order they were stored in, even when the list was rebuilt and reordered since.
TEST(Dynamics, BlowUpRestoresTheBackupWithItsSprings) {
  const State st = squeezed_packing(5, 0.97);
  EngineOptions o;
  o.threads = 1;
  ForceField ff;
  ff.pair.mu = 0.5;
  o.backup_interval = 50;
  o.max_overlap = 0.3;
  State relaxed = st;
  for (auto& v : relaxed.vel) v = Vec3{0.02, -0.01, 0.015};
  Simulation sim(relaxed, ff, o);
  sim.run(100);
  const ContactList before = sim.contacts();
  const State st100 = sim.state();
  ASSERT_GT(before.size(), 100u);
  sim.run(1);                                 // takes the backup of step 100
  sim.mutable_state().vel[0] = {30.0, 0, 0};  // drives rod 0 deep into its neighbours
  sim.invalidate();                           // rebuild: a new internal order
  EXPECT_THROW(sim.run(200), BlowUpError);
  EXPECT_EQ(sim.state().step, 100);
  for (std::size_t i = 0; i < st.size(); ++i) ASSERT_EQ(sim.state().pos[i], st100.pos[i]) << i;
  expect_same_contacts(sim.contacts(), before);
}

// FIRE moves positions and orientations and removes the overlaps of a random placement
// below the jamming density (l = 5, phi = 0.15): largest overlap < 1e-3 d, |F| < 1e-6.
TEST(Minimizer, RemovesOverlapsAndRotatesRods) {
  const double length = 5.0, lbox = 20.0;
  const double vp = RodShape::uniform(1.0, length, 1.0).volume();
  const int n = static_cast<int>(0.15 * lbox * lbox * lbox / vp);
  State st = random_periodic(n, length, lbox, 3);
  Simulation sim(st, ForceField{}, EngineOptions{});
  const MinimizeResult r = sim.minimize(MinimizeParams{});
  EXPECT_TRUE(r.converged) << r.steps << " steps, overlap " << r.max_overlap << " force " << r.max_force;
  EXPECT_LT(r.max_overlap, 1e-3);
  double turned = 0;
  for (std::size_t i = 0; i < st.size(); ++i)
    turned = std::max(turned, 1.0 - std::fabs(dot(st.axis(i), sim.state().axis(i))));
  EXPECT_GT(turned, 1e-3) << "the minimiser must rotate rods, not only translate them";
}

// Opening a periodic axis moves no rod.
TEST(Dynamics, OpenAxisMovesNothing) {
  State st = random_periodic(200, 3.0, 14.0, 11);
  EngineOptions o;
  o.check_overlap = false;
  Simulation sim(st, ForceField{}, o);
  sim.run(10);
  const State before = sim.state();
  sim.open_axis(1);
  EXPECT_FALSE(sim.state().box.periodic[1]);
  for (std::size_t i = 0; i < st.size(); ++i) ASSERT_EQ(sim.state().pos[i], before.pos[i]);
}

// Bad input is refused before any step, naming the value.
TEST(Inputs, ClearErrors) {
  auto expect_error = [](State st, EngineOptions o, const std::string& needle) {
    try {
      Simulation sim(st, ForceField{}, o);
      FAIL() << "expected an error containing '" << needle << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  State ok = random_periodic(10, 3.0, 14.0, 1);
  State nan = ok;
  nan.pos[3].y = std::nan("");
  expect_error(nan, EngineOptions{}, "NaN");
  State neg_d = ok;
  neg_d.shape.diameter = -1;
  expect_error(neg_d, EngineOptions{}, "diameter d = -1");
  State neg_l = ok;
  neg_l.shape.length = -2;
  expect_error(neg_l, EngineOptions{}, "length l = -2");
  State longrod = ok;
  longrod.shape = RodShape::uniform(1.0, 10.0, 1.0);
  expect_error(longrod, EngineOptions{}, "rod too long for the periodic box");
  EngineOptions big;
  big.dt = 1.0;
  expect_error(ok, big, "exceeds the stability limit");
  big.allow_large_dt = true;
  EXPECT_NO_THROW(Simulation(ok, ForceField{}, big));
}

// A run that blows up stops at once with the step, the rod ids and advice, and the state is the
// last good one (finite everywhere).
TEST(Inputs, BlowUpStopsWithDiagnosis) {
  State st = open_box_state(0.0);
  st.add_rod(0, {0, 0, 0}, Quat{});
  st.add_rod(1, {1.2, 0, 0}, Quat{});
  st.vel[1] = {-5.0, 0, 0};  // far too fast for the soft spring: overlap beyond d/2
  Simulation sim(st, frictionless_undamped(), EngineOptions{});
  try {
    sim.run(1000);
    FAIL() << "expected a blow-up";
  } catch (const BlowUpError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("step"), std::string::npos);
    EXPECT_NE(m.find("rods 0 and 1"), std::string::npos) << m;
    EXPECT_NE(m.find("Advice"), std::string::npos);
  }
  for (std::size_t i = 0; i < 2; ++i) EXPECT_TRUE(isfinite(sim.state().pos[i]));
}
