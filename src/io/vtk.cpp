#include "io/vtk.hpp"

#include <functional>

#include "io/atomic_file.hpp"
#include "io/text_io.hpp"

namespace rodpile::io {

using detail::append_double;
using detail::append_int;

namespace {

class XmlArrays {
 public:
  explicit XmlArrays(std::string& out) : o_(out) {}

  // A Float64 array whose tuple i has `ncomp` components produced by `get(i, comp)`.
  void real(const char* name, std::size_t n, int ncomp, const std::function<double(std::size_t, int)>& get) {
    o_ += "        <DataArray type=\"Float64\" Name=\"";
    o_ += name;
    o_ += "\" NumberOfComponents=\"";
    append_int(o_, ncomp);
    o_ += "\" format=\"ascii\">\n";
    for (std::size_t i = 0; i < n; ++i) {
      o_ += "         ";
      for (int c = 0; c < ncomp; ++c) {
        o_ += ' ';
        append_double(o_, get(i, c));
      }
      o_ += '\n';
    }
    o_ += "        </DataArray>\n";
  }

  void int64(const char* name, std::size_t n, const std::function<std::int64_t(std::size_t)>& get) {
    o_ += "        <DataArray type=\"Int64\" Name=\"";
    o_ += name;
    o_ += "\" format=\"ascii\">\n         ";
    for (std::size_t i = 0; i < n; ++i) {
      o_ += ' ';
      append_int(o_, get(i));
      if (i % 16 == 15 && i + 1 < n) o_ += "\n         ";
    }
    o_ += "\n        </DataArray>\n";
  }

 private:
  std::string& o_;
};

double comp(const Vec3& v, int c) { return v[c]; }

}  // namespace

std::string format_vtp(const State& s, VtkGeometry geometry) {
  const std::size_t n = s.size();
  std::vector<Vec3> axis(n), omega(n);
  for (std::size_t i = 0; i < n; ++i) {
    axis[i] = s.axis(i);
    omega[i] = s.omega(i);
  }
  const double d = s.shape.diameter, l = s.shape.length;
  const auto cos2 = [&axis](std::size_t i) { return axis[i].z * axis[i].z; };

  std::string o;
  o.reserve(2048 + n * 900);
  o += "<?xml version=\"1.0\"?>\n";
  o += "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n";
  o += "  <PolyData>\n";
  o += "    <FieldData>\n";
  o += "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\"> ";
  append_double(o, s.time);
  o += " </DataArray>\n";
  o += "      <DataArray type=\"Int64\" Name=\"Step\" NumberOfTuples=\"1\" format=\"ascii\"> ";
  append_int(o, s.step);
  o += " </DataArray>\n";
  o += "    </FieldData>\n";
  XmlArrays a(o);

  if (geometry == VtkGeometry::Centres) {
    o += "    <Piece NumberOfPoints=\"";
    append_int(o, static_cast<std::int64_t>(n));
    o += "\" NumberOfVerts=\"";
    append_int(o, static_cast<std::int64_t>(n));
    o += "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
    o += "      <PointData Scalars=\"cos2theta\" Vectors=\"axis\">\n";
    a.int64("id", n, [&](std::size_t i) { return s.id[i]; });
    a.real("axis", n, 3, [&](std::size_t i, int c) { return comp(axis[i], c); });
    a.real("orientation", n, 4, [&](std::size_t i, int c) {
      const Quat& q = s.quat[i];
      return c == 0 ? q.w : c == 1 ? q.x : c == 2 ? q.y : q.z;
    });
    a.real("length", n, 1, [&](std::size_t, int) { return l; });
    a.real("diameter", n, 1, [&](std::size_t, int) { return d; });
    a.real("velocity", n, 3, [&](std::size_t i, int c) { return comp(s.vel[i], c); });
    a.real("omega", n, 3, [&](std::size_t i, int c) { return comp(omega[i], c); });
    a.real("cos2theta", n, 1, [&](std::size_t i, int) { return cos2(i); });
    a.real("glyph_scale", n, 3, [&](std::size_t, int c) { return c == 0 ? l : d; });
    o += "      </PointData>\n";
    o += "      <Points>\n";
    a.real("Points", n, 3, [&](std::size_t i, int c) { return comp(s.pos[i], c); });
    o += "      </Points>\n";
    o += "      <Verts>\n";
    a.int64("connectivity", n, [](std::size_t i) { return static_cast<std::int64_t>(i); });
    a.int64("offsets", n, [](std::size_t i) { return static_cast<std::int64_t>(i + 1); });
    o += "      </Verts>\n";
  } else {
    const std::size_t np = 2 * n;
    o += "    <Piece NumberOfPoints=\"";
    append_int(o, static_cast<std::int64_t>(np));
    o += "\" NumberOfVerts=\"0\" NumberOfLines=\"";
    append_int(o, static_cast<std::int64_t>(n));
    o += "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
    o += "      <PointData Scalars=\"cos2theta\">\n";
    a.int64("id", np, [&](std::size_t p) { return s.id[p / 2]; });
    a.real("diameter", np, 1, [&](std::size_t, int) { return d; });
    a.real("radius", np, 1, [&](std::size_t, int) { return 0.5 * d; });
    a.real("cos2theta", np, 1, [&](std::size_t p, int) { return cos2(p / 2); });
    o += "      </PointData>\n";
    o += "      <CellData Scalars=\"cos2theta\" Vectors=\"axis\">\n";
    a.int64("id", n, [&](std::size_t i) { return s.id[i]; });
    a.real("diameter", n, 1, [&](std::size_t, int) { return d; });
    a.real("length", n, 1, [&](std::size_t, int) { return l; });
    a.real("cos2theta", n, 1, [&](std::size_t i, int) { return cos2(i); });
    a.real("axis", n, 3, [&](std::size_t i, int c) { return comp(axis[i], c); });
    a.real("velocity", n, 3, [&](std::size_t i, int c) { return comp(s.vel[i], c); });
    a.real("omega", n, 3, [&](std::size_t i, int c) { return comp(omega[i], c); });
    o += "      </CellData>\n";
    o += "      <Points>\n";
    a.real("Points", np, 3, [&](std::size_t p, int c) {
      const std::size_t i = p / 2;
      const double sgn = (p % 2 == 0) ? -1.0 : 1.0;
      return s.pos[i][c] + sgn * 0.5 * l * axis[i][c];
    });
    o += "      </Points>\n";
    o += "      <Lines>\n";
    a.int64("connectivity", np, [](std::size_t p) { return static_cast<std::int64_t>(p); });
    a.int64("offsets", n, [](std::size_t i) { return static_cast<std::int64_t>(2 * (i + 1)); });
    o += "      </Lines>\n";
  }
  o += "    </Piece>\n";
  o += "  </PolyData>\n";
  o += "</VTKFile>\n";
  return o;
}

void write_vtp(const std::string& path, const State& s, VtkGeometry geometry) {
  detail::TextWriter w(path, detail::TextWriter::Mode::Truncate);
  w.write(format_vtp(s, geometry));
  w.close();
}

std::string format_walls_vtp(const std::vector<Wall>& walls, const Box& box, double t) {
  constexpr int kSegments = 48;
  std::vector<Vec3> pts;
  std::vector<std::vector<std::int64_t>> polys;
  std::vector<std::int64_t> ids;
  const Vec3 centre = 0.5 * (box.lo + box.hi);
  const double half = 0.5 * norm(box.hi - box.lo);
  for (const Wall& w : walls) {
    const Vec3 sh = wall_shift(w, t);
    if (w.shape == WallShape::rect) {
      const Vec3 o = w.origin + sh, ev = cross(w.normal, w.edge_u);
      const std::int64_t b = static_cast<std::int64_t>(pts.size());
      for (const auto& [s1, s2] : {std::pair{-1.0, -1.0}, {1.0, -1.0}, {1.0, 1.0}, {-1.0, 1.0}})
        pts.push_back(o + (s1 * w.half_u) * w.edge_u + (s2 * w.half_v) * ev);
      polys.push_back({b, b + 1, b + 2, b + 3});
      ids.push_back(w.id);
      continue;
    }
    if (w.shape == WallShape::plane) {
      const Vec3 o = w.origin + sh, n = w.normal;
      const Vec3 c = centre - dot(centre - o, n) * n;
      const Vec3 a = std::fabs(n.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
      const Vec3 e1 = cross(n, a) / norm(cross(n, a)), e2 = cross(n, e1);
      const std::int64_t b = static_cast<std::int64_t>(pts.size());
      for (const auto& [s1, s2] : {std::pair{-1.0, -1.0}, {1.0, -1.0}, {1.0, 1.0}, {-1.0, 1.0}})
        pts.push_back(c + half * (s1 * e1 + s2 * e2));
      polys.push_back({b, b + 1, b + 2, b + 3});
      ids.push_back(w.id);
      continue;
    }
    const double z0 = std::isfinite(w.z_lo) ? w.z_lo : box.lo.z;
    const double z1 = std::isfinite(w.z_hi) ? w.z_hi : std::max(box.hi.z, z0 + 1.0);
    const std::int64_t b = static_cast<std::int64_t>(pts.size());
    for (int k = 0; k < kSegments; ++k) {
      const double ph = 2.0 * 3.14159265358979323846 * k / kSegments;
      for (const double z : {z0, z1}) {
        const double R = std::max(0.0, w.radius + w.slope * (z - w.origin.z));
        pts.push_back(Vec3{w.origin.x + R * std::cos(ph), w.origin.y + R * std::sin(ph), z} + sh);
      }
    }
    for (int k = 0; k < kSegments; ++k) {
      const std::int64_t p = b + 2 * k, q = b + 2 * ((k + 1) % kSegments);
      polys.push_back({p, q, q + 1, p + 1});
      ids.push_back(w.id);
    }
  }
  std::string o;
  XmlArrays a(o);
  o += "<?xml version=\"1.0\"?>\n";
  o += "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n";
  o += "  <PolyData>\n    <FieldData>\n";
  o += "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\"> ";
  append_double(o, t);
  o += " </DataArray>\n    </FieldData>\n    <Piece NumberOfPoints=\"";
  append_int(o, static_cast<std::int64_t>(pts.size()));
  o += "\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"";
  append_int(o, static_cast<std::int64_t>(polys.size()));
  o += "\">\n      <CellData Scalars=\"wall_id\">\n";
  a.int64("wall_id", ids.size(), [&](std::size_t i) { return ids[i]; });
  o += "      </CellData>\n      <Points>\n";
  a.real("Points", pts.size(), 3, [&](std::size_t i, int c) { return comp(pts[i], c); });
  o += "      </Points>\n      <Polys>\n";
  std::vector<std::int64_t> conn, offs;
  for (const auto& p : polys) {
    conn.insert(conn.end(), p.begin(), p.end());
    offs.push_back(static_cast<std::int64_t>(conn.size()));
  }
  a.int64("connectivity", conn.size(), [&](std::size_t i) { return conn[i]; });
  a.int64("offsets", offs.size(), [&](std::size_t i) { return offs[i]; });
  o += "      </Polys>\n    </Piece>\n  </PolyData>\n</VTKFile>\n";
  return o;
}

void write_walls_vtp(const std::string& path, const std::vector<Wall>& walls, const Box& box, double t) {
  detail::TextWriter w(path, detail::TextWriter::Mode::Truncate);
  w.write(format_walls_vtp(walls, box, t));
  w.close();
}

void write_pvd(const std::string& path, const std::vector<std::pair<double, std::string>>& frames) {
  std::string o;
  o += "<?xml version=\"1.0\"?>\n";
  o += "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n";
  for (const auto& [t, file] : frames) {
    o += "    <DataSet timestep=\"";
    append_double(o, t);
    o += "\" group=\"\" part=\"0\" file=\"";
    for (char c : file) {
      switch (c) {
        case '&':
          o += "&amp;";
          break;
        case '"':
          o += "&quot;";
          break;
        case '<':
          o += "&lt;";
          break;
        case '>':
          o += "&gt;";
          break;
        default:
          o += c;
      }
    }
    o += "\"/>\n";
  }
  o += "  </Collection>\n</VTKFile>\n";
  write_file_atomic(path, o);
}

}  // namespace rodpile::io
