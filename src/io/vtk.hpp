#pragma once
// VTK XML PolyData (.vtp) snapshots for ParaView / VTK readers (ASCII, 17 significant digits).
//
// VtkGeometry::Centres: one point per rod at its centre with a vertex cell each, and point data
//   id (Int64), axis (3), orientation (4: w x y z), length, diameter, velocity (3), omega (3),
//   cos2theta, glyph_scale (3: length, diameter, diameter - for the Glyph filter's "Scale by
//   Components" with a cylinder source turned onto x; see docs/paraview.md).
// VtkGeometry::Segments: two points per rod (backbone ends, centre -/+ (l/2) axis) joined by one
//   VTK_LINE cell; cell data id, diameter, length, cos2theta, axis, velocity, omega; point data
//   id, diameter, radius, cos2theta, so Tube (radius d/2) plus sphere glyphs at the points give
//   spherocylinders.
// Field data: TimeValue (ParaView's time), Step.
#include <string>
#include <utility>
#include <vector>

#include "core/state.hpp"
#include "physics/wall.hpp"

namespace rodpile::io {

enum class VtkGeometry { Centres, Segments };

std::string format_vtp(const State& s, VtkGeometry geometry = VtkGeometry::Centres);
void write_vtp(const std::string& path, const State& s, VtkGeometry geometry = VtkGeometry::Centres);

/// The walls at time t as polygons, where they are then (wall_shift): a plane as a square patch
/// centred below the box's centre, its side the box's diagonal; a cylinder or cone as a band of
/// 48 quads from z_lo to z_hi (the box's heights where unbounded). Cell data: wall_id. For
/// ParaView next to the frames (traj/walls.<step>.vtp; docs/paraview.md).
std::string format_walls_vtp(const std::vector<Wall>& walls, const Box& box, double t);
void write_walls_vtp(const std::string& path, const std::vector<Wall>& walls, const Box& box, double t);

/// ParaView collection file (.pvd) listing (time, file) pairs, file names relative to the .pvd.
void write_pvd(const std::string& path, const std::vector<std::pair<double, std::string>>& frames);

}  // namespace rodpile::io
