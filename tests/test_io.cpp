// I/O layer: dumps (plain, gzip, trajectories, foreign LAMMPS files, errors), third-party readers
// (ASE for dumps, VTK for .vtp), checkpoints (bit-exact round trip, refusal of damaged files),
// atomic writes and contact dumps.
#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "io/atomic_file.hpp"
#include "io/checkpoint.hpp"
#include "io/contacts_dump.hpp"
#include "io/dump.hpp"
#include "io/vtk.hpp"
#include "test_helpers.hpp"

using namespace rodpile;
namespace fs = std::filesystem;
using rodpile::testing::slurp;
using rodpile::testing::spit;

namespace {

class IoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("rodpile_io_" + std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

State make_state(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  State s;
  s.box.lo = {-3.25, 0.0, 0.0};
  s.box.hi = {3.25, 7.1, 20.000000000000004};
  s.box.periodic = {true, true, false};
  s.shape = RodShape::uniform(1.0, 5.5, 1.0);
  s.time = 12.345678901234567;
  s.step = 987654321;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 axis{u(rng), u(rng), u(rng)};
    Quat q = normalized(Quat{u(rng), u(rng), u(rng), u(rng)});
    if (i == 0) q = quat_from_axis(axis / norm(axis));
    s.add_rod(static_cast<std::int64_t>(3 * i + 7), {3.2 * u(rng), 3.5 + 3.5 * u(rng), 10 + 9.9 * u(rng)}, q);
    s.vel[i] = {u(rng), u(rng), 1e-300 * u(rng)};
    s.angmom[i] = {u(rng) / 3.0, -0.0, u(rng) * 1e7};
    s.image[i] = {static_cast<int>(i % 5) - 2, -static_cast<int>(i), 0};
  }
  return s;
}

// Bitwise comparison: EXPECT_EQ on doubles would accept -0 == +0.
void expect_bits(double a, double b, const char* what, std::size_t i) {
  EXPECT_EQ(std::bit_cast<std::uint64_t>(a), std::bit_cast<std::uint64_t>(b))
      << what << "[" << i << "]: " << a << " vs " << b;
}
void expect_bits(const Vec3& a, const Vec3& b, const char* what, std::size_t i) {
  for (int k = 0; k < 3; ++k) expect_bits(a[k], b[k], what, i);
}

void expect_same_state(const State& a, const State& b) {
  ASSERT_EQ(a.size(), b.size());
  expect_bits(a.box.lo, b.box.lo, "box.lo", 0);
  expect_bits(a.box.hi, b.box.hi, "box.hi", 0);
  EXPECT_EQ(a.box.periodic, b.box.periodic);
  expect_bits(a.shape.diameter, b.shape.diameter, "diameter", 0);
  expect_bits(a.shape.length, b.shape.length, "length", 0);
  expect_bits(a.shape.mass, b.shape.mass, "mass", 0);
  expect_bits(a.shape.inertia_perp, b.shape.inertia_perp, "I_perp", 0);
  expect_bits(a.shape.inertia_axial, b.shape.inertia_axial, "I_par", 0);
  expect_bits(a.time, b.time, "time", 0);
  EXPECT_EQ(a.step, b.step);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.id[i], b.id[i]);
    expect_bits(a.pos[i], b.pos[i], "pos", i);
    expect_bits(a.quat[i].w, b.quat[i].w, "quat.w", i);
    expect_bits(a.quat[i].x, b.quat[i].x, "quat.x", i);
    expect_bits(a.quat[i].y, b.quat[i].y, "quat.y", i);
    expect_bits(a.quat[i].z, b.quat[i].z, "quat.z", i);
    expect_bits(a.vel[i], b.vel[i], "vel", i);
    expect_bits(a.angmom[i], b.angmom[i], "angmom", i);
    EXPECT_EQ(a.image[i], b.image[i]) << i;
  }
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "<no exception>";
}

bool python_has(const std::string& module) {
  const std::string cmd = "/usr/bin/python3 -c 'import " + module + "' >/dev/null 2>&1";
  return std::system(cmd.c_str()) == 0;
}

nlohmann::json run_py(const std::string& script, const std::string& in, const std::string& out) {
  const std::string cmd = "/usr/bin/python3 '" + rodpile::testing::source_dir() + "/tests/py/" + script +
                          "' '" + in + "' '" + out + "'";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << cmd;
  std::ifstream f(out);
  if (!f) return {};
  return nlohmann::json::parse(f);
}

}  // namespace

// ------------------------------------------------------------------------------------ dumps

TEST_F(IoTest, DumpRoundTripIsBitwise) {
  const State s = make_state(57, 1);
  io::write_dump(path("a.dump"), s);
  expect_same_state(s, io::read_dump(path("a.dump")));
}

TEST_F(IoTest, DumpRoundTripGzip) {
  const State s = make_state(40, 2);
  io::write_dump(path("a.dump.gz"), s);
  const std::string raw = slurp(path("a.dump.gz"));
  ASSERT_GE(raw.size(), 2u);
  EXPECT_EQ(static_cast<unsigned char>(raw[0]), 0x1f);  // gzip magic
  EXPECT_EQ(static_cast<unsigned char>(raw[1]), 0x8b);
  expect_same_state(s, io::read_dump(path("a.dump.gz")));
}

TEST_F(IoTest, DumpHeaderCarriesOvitoColumns) {
  State s = make_state(2, 3);
  s.box.periodic = {true, false, false};
  io::write_dump(path("h.dump"), s);
  const std::string text = slurp(path("h.dump"));
  EXPECT_EQ(text.rfind("ITEM: TIME\n", 0), 0u);
  EXPECT_NE(text.find("\nITEM: TIMESTEP\n987654321\n"), std::string::npos);
  EXPECT_NE(text.find("\nITEM: NUMBER OF ATOMS\n2\n"), std::string::npos);
  EXPECT_NE(text.find("\nITEM: BOX BOUNDS pp ff ff\n"), std::string::npos);
  EXPECT_NE(
      text.find("\nITEM: ATOMS id type x y z quatw quati quatj quatk shapex shapey shapez vx vy vz omegax "
                "omegay omegaz angmomx angmomy angmomz ix iy iz cos2theta\n"),
      std::string::npos);
}

// What OVITO draws for a one-rod file, reproduced from its documented/implemented rules:
// quati/quatj/quatk/quatw -> Orientation.X/Y/Z/W; shapex/y/z -> Aspherical Shape, halved on
// import; spherocylinder radius = AsphericalShape.X, cylinder length = AsphericalShape.Z along the
// rotated body z axis, centred on the position, with hemispherical caps on both ends.
TEST_F(IoTest, OvitoMappingOnOneRod) {
  State s;
  s.box = Box{{0, 0, 0}, {20, 20, 20}, {true, true, false}};
  s.shape = RodShape::uniform(0.8, 6.0, 1.0);
  const Vec3 u = Vec3{1.0, 2.0, 2.0} / 3.0;
  s.add_rod(1, {10, 10, 10}, quat_from_axis(u));
  io::write_dump(path("one.dump"), s);

  std::istringstream in(slurp(path("one.dump")));
  std::string line, header, row;
  while (std::getline(in, line))
    if (line.rfind("ITEM: ATOMS", 0) == 0) {
      header = line;
      std::getline(in, row);
    }
  std::vector<std::string> names, values;
  {
    std::istringstream h(header), r(row);
    std::string t;
    h >> t >> t;  // "ITEM:" "ATOMS"
    while (h >> t) names.push_back(t);
    while (r >> t) values.push_back(t);
  }
  ASSERT_EQ(names.size(), values.size());
  const auto col = [&](const std::string& n) {
    for (std::size_t k = 0; k < names.size(); ++k)
      if (names[k] == n) return std::stod(values[k]);
    ADD_FAILURE() << "missing column " << n;
    return 0.0;
  };
  // OVITO's property values after import.
  const Quat orient{col("quatw"), col("quati"), col("quatj"), col("quatk")};
  const Vec3 aspherical{0.5 * col("shapex"), 0.5 * col("shapey"), 0.5 * col("shapez")};
  const double radius = aspherical.x, cyl_len = aspherical.z;
  const Vec3 dir = rotate(orient, Vec3{0, 0, cyl_len});
  const Vec3 centre{col("x"), col("y"), col("z")};
  const Vec3 p0 = centre - 0.5 * dir, p1 = centre + 0.5 * dir;
  // Our rod: backbone ends at centre -/+ (l/2) u, radius d/2.
  const Vec3 e0 = s.pos[0] - 0.5 * s.shape.length * u, e1 = s.pos[0] + 0.5 * s.shape.length * u;
  EXPECT_DOUBLE_EQ(radius, 0.4);
  EXPECT_DOUBLE_EQ(cyl_len, 6.0);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(p0[k], e0[k], 1e-12);
    EXPECT_NEAR(p1[k], e1[k], 1e-12);
  }
  EXPECT_NEAR(col("cos2theta"), u.z * u.z, 1e-15);
}

TEST_F(IoTest, TrajectoryAppendAndFramePicking) {
  std::vector<State> frames;
  for (unsigned k = 0; k < 4; ++k) {
    frames.push_back(make_state(10 + k, 10 + k));
    frames.back().step = 1000 * k;
  }
  for (const char* name : {"traj.dump", "traj.dump.gz"}) {
    const std::string p = path(name);
    {
      io::DumpWriter w(p);
      for (int k = 0; k < 3; ++k) w.write(frames[k]);
      EXPECT_EQ(w.frames_written(), 3u);
    }
    {
      io::DumpWriter w(p, io::DumpWriter::Mode::Append);  // e.g. after a restart
      w.write(frames[3]);
    }
    EXPECT_EQ(io::count_dump_frames(p), 4u) << name;
    expect_same_state(frames[2], io::read_dump(p, 2));
    const auto all = io::read_dump_all(p);
    ASSERT_EQ(all.size(), 4u);
    for (int k = 0; k < 4; ++k) expect_same_state(frames[k], all[k]);
    io::DumpReader r(p);
    State st;
    ASSERT_TRUE(r.skip());
    ASSERT_TRUE(r.next(st));
    EXPECT_EQ(st.step, 1000);
    EXPECT_EQ(r.frame_index(), 2u);
    EXPECT_EQ(r.columns(), io::dump_columns());
    const std::string err = error_of([&] { io::read_dump(p, 7); });
    EXPECT_NE(err.find("frame 7"), std::string::npos) << err;
  }
}

TEST_F(IoTest, ReadsForeignLammpsDump) {
  // Columns in another order, an ITEM: UNITS section, no quaternions and no shape: axis along z.
  spit(path("lmp.dump"),
       "ITEM: UNITS\nlj\nITEM: TIMESTEP\n42\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS pp pp fm\n"
       "0 10\n0 10\n-1 11\nITEM: ATOMS x y z id type vx vy vz c_foo\n"
       "1 2 3 5 1 0.5 0 0 9\n4 5 6 2 1 0 0 0 9\n7 8 9.25 9 2 0 0 -1 9\n");
  const State s = io::read_dump(path("lmp.dump"));
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.step, 42);
  EXPECT_EQ(s.id[0], 5);
  EXPECT_EQ(s.id[2], 9);
  EXPECT_EQ(s.pos[2].z, 9.25);
  EXPECT_EQ(s.vel[0].x, 0.5);
  EXPECT_EQ(s.box.periodic, (std::array<bool, 3>{true, true, false}));
  EXPECT_EQ(s.box.lo.z, -1.0);
  EXPECT_EQ(s.axis(1).z, 1.0);

  // Shape from shapex/shapez (LAMMPS-ellipsoid-style columns without our RODPILE SHAPE item), and
  // angular momentum derived from omega.
  spit(path("shape.dump"),
       "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n"
       "ITEM: ATOMS id x y z quatw quati quatj quatk shapex shapey shapez omegax omegay omegaz\n"
       "1 0.5 0.5 0.5 1 0 0 0 1 1 8 0.25 0 1\n");
  const State t = io::read_dump(path("shape.dump"));
  EXPECT_EQ(t.shape.diameter, 1.0);
  EXPECT_EQ(t.shape.length, 4.0);
  EXPECT_NEAR(t.omega(0).x, 0.25, 1e-14);
  EXPECT_NEAR(t.omega(0).z, 1.0, 1e-14);
}

TEST_F(IoTest, MalformedDumpsGiveFileAndLine) {
  const State s = make_state(3, 4);
  const std::string good = io::format_dump_frame(s);
  const auto expect_error = [&](const std::string& text, const std::string& where, const std::string& what) {
    spit(path("bad.dump"), text);
    const std::string err = error_of([&] { io::read_dump(path("bad.dump")); });
    EXPECT_NE(err.find(path("bad.dump") + ":" + where), std::string::npos) << err;
    EXPECT_NE(err.find(what), std::string::npos) << err;
  };
  // Line 14 is the first atom row (2 TIME + 2 TIMESTEP + 2 NUMBER + 4 BOX + 2 SHAPE + 1 ATOMS).
  std::string t = good;
  const auto row1 = t.find('\n', t.find("ITEM: ATOMS")) + 1;
  t.insert(t.find('\n', row1), " 17");
  expect_error(t, "14:", "expected 25 columns, found 26");

  t = good;
  t.replace(t.find(' ', row1 + 3) + 1, 0, "x");  // garble the x coordinate of row 1
  expect_error(t, "14:", "column 'x': expected a number");

  t = good.substr(0, good.rfind('\n', good.size() - 2) + 1);  // drop the last row
  expect_error(t, "15:", "expected 3 atom rows, found 2");

  t = good;
  t.replace(t.find("ITEM: NUMBER OF ATOMS\n") + 22, 1, "x");
  expect_error(t, "6:", "expected a non-negative atom count");

  expect_error("hello world\n", "1:", "expected an 'ITEM:' line");
  expect_error(
      "ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
      "ITEM: ATOMS id type\n1 1\n",
      "9:", "no position columns");
  EXPECT_NE(error_of([&] { io::read_dump(path("missing.dump")); }).find("missing.dump"), std::string::npos);
}

TEST_F(IoTest, AseReadsOurDump) {
  if (!python_has("ase.io")) GTEST_SKIP() << "/usr/bin/python3 has no ase (Debian python3-ase)";
  std::vector<State> frames = {make_state(6, 5), make_state(9, 6)};
  {
    io::DumpWriter w(path("ase.dump"));
    for (const auto& f : frames) w.write(f);
  }
  const auto j = run_py("ase_dump_to_json.py", path("ase.dump"), path("ase.json"));
  ASSERT_TRUE(j.contains("frames"));
  ASSERT_EQ(j["frames"].size(), frames.size());
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const State& s = frames[f];
    const auto& a = j["frames"][f];
    // ASE sorts atoms by id; our ids increase with the slot, so the order is the same.
    ASSERT_EQ(a["positions"].size(), s.size());
    for (std::size_t i = 0; i < s.size(); ++i)
      for (int k = 0; k < 3; ++k) EXPECT_EQ(a["positions"][i][k].get<double>(), s.pos[i][k]) << f << " " << i;
    for (int k = 0; k < 3; ++k) {
      for (int m = 0; m < 3; ++m)
        EXPECT_DOUBLE_EQ(a["cell"][k][m].get<double>(), k == m ? s.box.length(k) : 0.0);
      EXPECT_EQ(a["celldisp"][k].get<double>(), s.box.lo[k]);
      EXPECT_EQ(a["pbc"][k].get<bool>(), s.box.periodic[k]);
    }
  }
}

// -------------------------------------------------------------------------------------- VTK

TEST_F(IoTest, VtkReaderReadsCentres) {
  if (!python_has("vtk")) GTEST_SKIP() << "/usr/bin/python3 has no vtk (Debian python3-vtk9)";
  const State s = make_state(11, 7);
  io::write_vtp(path("c.vtp"), s);
  const auto j = run_py("vtp_to_json.py", path("c.vtp"), path("c.json"));
  ASSERT_EQ(j["points"].size(), s.size());
  const auto& pd = j["point_data"];
  for (const char* name :
       {"id", "axis", "orientation", "length", "diameter", "velocity", "omega", "cos2theta", "glyph_scale"})
    EXPECT_TRUE(pd.contains(name)) << name;
  EXPECT_EQ(pd["axis"]["ncomp"], 3);
  EXPECT_EQ(pd["orientation"]["ncomp"], 4);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3 u = s.axis(i), w = s.omega(i);
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(j["points"][i][k].get<double>(), s.pos[i][k]);
      EXPECT_EQ(pd["axis"]["values"][3 * i + k].get<double>(), u[k]);
      EXPECT_EQ(pd["velocity"]["values"][3 * i + k].get<double>(), s.vel[i][k]);
      EXPECT_EQ(pd["omega"]["values"][3 * i + k].get<double>(), w[k]);
    }
    EXPECT_EQ(pd["orientation"]["values"][4 * i].get<double>(), s.quat[i].w);
    EXPECT_EQ(pd["orientation"]["values"][4 * i + 3].get<double>(), s.quat[i].z);
    EXPECT_EQ(pd["id"]["values"][i].get<double>(), static_cast<double>(s.id[i]));
    EXPECT_EQ(pd["length"]["values"][i].get<double>(), s.shape.length);
    EXPECT_EQ(pd["diameter"]["values"][i].get<double>(), s.shape.diameter);
    EXPECT_EQ(pd["cos2theta"]["values"][i].get<double>(), u.z * u.z);
    EXPECT_EQ(j["cells"][i]["type"], 1);  // VTK_VERTEX
  }
  EXPECT_EQ(j["field_data"]["TimeValue"]["values"][0].get<double>(), s.time);
}

TEST_F(IoTest, VtkReaderReadsSegments) {
  if (!python_has("vtk")) GTEST_SKIP() << "/usr/bin/python3 has no vtk (Debian python3-vtk9)";
  const State s = make_state(5, 8);
  io::write_vtp(path("s.vtp"), s, io::VtkGeometry::Segments);
  const auto j = run_py("vtp_to_json.py", path("s.vtp"), path("s.json"));
  ASSERT_EQ(j["points"].size(), 2 * s.size());
  ASSERT_EQ(j["cells"].size(), s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    EXPECT_EQ(j["cells"][i]["type"], 3);  // VTK_LINE
    EXPECT_EQ(j["cells"][i]["points"],
              (std::vector<int>{static_cast<int>(2 * i), static_cast<int>(2 * i + 1)}));
    const Vec3 u = s.axis(i);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(j["points"][2 * i][k].get<double>(), s.pos[i][k] - 0.5 * s.shape.length * u[k], 1e-12);
      EXPECT_NEAR(j["points"][2 * i + 1][k].get<double>(), s.pos[i][k] + 0.5 * s.shape.length * u[k], 1e-12);
    }
    EXPECT_EQ(j["cell_data"]["diameter"]["values"][i].get<double>(), s.shape.diameter);
    EXPECT_EQ(j["cell_data"]["id"]["values"][i].get<double>(), static_cast<double>(s.id[i]));
    EXPECT_EQ(j["point_data"]["radius"]["values"][2 * i].get<double>(), 0.5 * s.shape.diameter);
  }
}

TEST_F(IoTest, PvdListsFrames) {
  io::write_pvd(path("run.pvd"), {{0.0, "f0.vtp"}, {0.5, "f1.vtp"}});
  const std::string t = slurp(path("run.pvd"));
  EXPECT_NE(t.find("timestep=\"0.5\" group=\"\" part=\"0\" file=\"f1.vtp\""), std::string::npos) << t;
}

// ------------------------------------------------------------------------------- checkpoints

namespace {
CheckpointData make_checkpoint() {
  CheckpointData d;
  d.state = make_state(23, 9);
  for (std::size_t i = 0; i < d.state.size(); ++i) {
    d.force.push_back({0.1 * i, -1e-17, 3.0});
    d.torque.push_back({-0.0, 1.0 / 3.0, 2e200});
  }
  d.pair_history = {{7, 10, {1e-3, -2e-3, 0.0}}, {10, 13, {4, 5, 6}}};
  d.floor_history = {{7, 0, {0.5, 0.25, 0}}, {13, 1, {-0.5, 0, 0}}};
  d.rng_state = {0x0123456789abcdefull, ~0ull, 0};
  d.config_toml = "[system]\nn_rods = 23\nname = \"ckpt \\u00e9\"\n";
  d.stage_index = 2;
  d.stage_step = 123456789012;
  d.scalars = {{"floor_z", 0.5}, {"rest_timer", 1e-9}, {"", -1.0}};
  return d;
}
}  // namespace

TEST_F(IoTest, CheckpointRoundTripIsBitExact) {
  const CheckpointData d = make_checkpoint();
  io::write_checkpoint(path("c.ckpt"), d);
  const CheckpointData r = io::read_checkpoint(path("c.ckpt"));
  expect_same_state(d.state, r.state);
  ASSERT_EQ(r.force.size(), d.force.size());
  for (std::size_t i = 0; i < d.force.size(); ++i) {
    expect_bits(d.force[i], r.force[i], "force", i);
    expect_bits(d.torque[i], r.torque[i], "torque", i);
  }
  ASSERT_EQ(r.pair_history.size(), 2u);
  EXPECT_EQ(r.pair_history[1].id_i, 10);
  EXPECT_EQ(r.pair_history[1].id_j, 13);
  expect_bits(r.pair_history[0].xi, d.pair_history[0].xi, "pair xi", 0);
  ASSERT_EQ(r.floor_history.size(), 2u);
  EXPECT_EQ(r.floor_history[1].cap, 1);
  expect_bits(r.floor_history[1].xi, d.floor_history[1].xi, "floor xi", 1);
  EXPECT_EQ(r.rng_state, d.rng_state);
  EXPECT_EQ(r.config_toml, d.config_toml);
  EXPECT_EQ(r.stage_index, 2);
  EXPECT_EQ(r.stage_step, 123456789012);
  EXPECT_EQ(r.scalars, d.scalars);
  // Encoding the decoded data reproduces the file byte for byte.
  EXPECT_EQ(io::encode_checkpoint(r), io::read_file_bytes(path("c.ckpt")));
  // No temporary left behind by the atomic write.
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) files += e.is_regular_file();
  EXPECT_EQ(files, 1u);
}

TEST_F(IoTest, CheckpointEmptyStateRoundTrips) {
  CheckpointData d;
  io::write_checkpoint(path("e.ckpt"), d);
  const CheckpointData r = io::read_checkpoint(path("e.ckpt"));
  EXPECT_EQ(r.state.size(), 0u);
  EXPECT_TRUE(r.config_toml.empty());
}

TEST_F(IoTest, CheckpointRefusesDamagedFiles) {
  const auto bytes = io::encode_checkpoint(make_checkpoint());
  const auto write_bytes = [&](const std::string& name, const std::vector<std::uint8_t>& b) {
    spit(path(name), std::string(b.begin(), b.end()));
    return path(name);
  };
  const auto refused = [&](const std::string& p, const std::string& what) {
    const std::string err = error_of([&] { io::read_checkpoint(p); });
    EXPECT_NE(err.find(p), std::string::npos) << err;
    EXPECT_NE(err.find(what), std::string::npos) << err;
  };

  auto cut = bytes;
  cut.resize(bytes.size() / 2);
  refused(write_bytes("half.ckpt", cut), "truncated");
  cut.resize(20);
  refused(write_bytes("head.ckpt", cut), "truncated");

  for (std::size_t at : {bytes.size() / 2, bytes.size() - 1, std::size_t{60}}) {
    auto flipped = bytes;
    flipped[at] ^= 0x10;
    refused(write_bytes("flip.ckpt", flipped), "checksum mismatch");
  }
  auto header = bytes;
  header[30] ^= 0x01;  // payload length field
  refused(write_bytes("hdr.ckpt", header), "corrupt header");

  auto version = bytes;
  version[12] = 99;
  refused(write_bytes("v99.ckpt", version), "unsupported checkpoint format version 99");

  spit(path("foreign.ckpt"), "ITEM: TIMESTEP\n0\n");
  refused(path("foreign.ckpt"), "not a rodpile checkpoint");
  spit(path("empty.ckpt"), "");
  refused(path("empty.ckpt"), "not a rodpile checkpoint");
  refused(path("absent.ckpt"), "cannot open");
}

// ------------------------------------------------------------------------------ atomic file

TEST_F(IoTest, AtomicWriteReplacesContent) {
  const std::string p = path("summary.json");
  io::write_file_atomic(p, std::string_view("{\"a\": 1}\n"));
  io::write_file_atomic(p, std::string_view("{\"b\": 2}\n"));
  EXPECT_EQ(slurp(p), "{\"b\": 2}\n");
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) files += e.is_regular_file();
  EXPECT_EQ(files, 1u);
  const std::string err =
      error_of([&] { io::write_file_atomic(path("no/such/dir/x.json"), std::string_view("x")); });
  EXPECT_NE(err.find("no/such/dir/x.json"), std::string::npos) << err;
}

// ----------------------------------------------------------------------------- contact dumps

TEST_F(IoTest, ContactDumpRoundTrip) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  io::ContactFrame f;
  f.step = 77;
  f.time = 0.1 + 0.2;
  f.box = Box{{0, 0, 0}, {5, 6, 7}, {true, true, false}};
  for (int c = 0; c < 9; ++c) {
    ContactRecord r;
    r.id_i = c;
    r.id_j = c % 3 == 0 ? -1 : c + 4;
    r.cap = c % 3 == 0 ? c % 2 : -1;
    r.point = {u(rng), u(rng), u(rng)};
    r.normal = {u(rng), -0.0, u(rng)};
    r.overlap = 1e-5 * u(rng);
    r.s_i = u(rng);
    r.s_j = u(rng);
    r.fn = {u(rng), u(rng), u(rng)};
    r.ft = {u(rng), u(rng), 1e-310};
    r.xi = {u(rng), u(rng), u(rng)};
    r.sliding = c % 2;
    r.end_i = c % 4 == 1;
    r.end_j = c % 5 == 2;
    f.contacts.push_back(r);
  }
  for (const char* name : {"c.dump", "c.dump.gz"}) {
    const std::string p = path(name);
    {
      io::ContactDumpWriter w(p);
      w.write(f);
      io::ContactFrame empty;
      empty.step = 78;
      w.write(empty);
    }
    const auto all = io::read_contacts_dump_all(p);
    ASSERT_EQ(all.size(), 2u);
    EXPECT_TRUE(all[1].contacts.empty());
    EXPECT_EQ(all[1].step, 78);
    const io::ContactFrame g = io::read_contacts_dump(p, 0);
    EXPECT_EQ(g.step, 77);
    expect_bits(g.time, f.time, "time", 0);
    EXPECT_EQ(g.box.periodic, f.box.periodic);
    ASSERT_EQ(g.contacts.size(), f.contacts.size());
    for (std::size_t i = 0; i < f.contacts.size(); ++i) {
      const auto &a = f.contacts[i], &b = g.contacts[i];
      EXPECT_EQ(a.id_i, b.id_i);
      EXPECT_EQ(a.id_j, b.id_j);
      EXPECT_EQ(a.cap, b.cap);
      expect_bits(a.point, b.point, "point", i);
      expect_bits(a.normal, b.normal, "normal", i);
      expect_bits(a.overlap, b.overlap, "overlap", i);
      expect_bits(a.s_i, b.s_i, "s_i", i);
      expect_bits(a.s_j, b.s_j, "s_j", i);
      expect_bits(a.fn, b.fn, "fn", i);
      expect_bits(a.ft, b.ft, "ft", i);
      expect_bits(a.xi, b.xi, "xi", i);
      EXPECT_EQ(a.sliding, b.sliding);
      EXPECT_EQ(a.end_i, b.end_i);
      EXPECT_EQ(a.end_j, b.end_j);
    }
  }
  const std::string text = slurp(path("c.dump"));
  EXPECT_NE(text.find("ITEM: NUMBER OF ENTRIES\n9\n"), std::string::npos);
  EXPECT_NE(text.find("ITEM: ENTRIES id_i id_j cap pointx"), std::string::npos);
}
