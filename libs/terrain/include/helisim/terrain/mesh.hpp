#pragma once
/// @file mesh.hpp
/// Terrain geometry: triangle meshes in the earth frame (NED, metres), heightmap grids turned into meshes, and the
/// built-in procedural terrains, so that a run needs no terrain file. No file I/O here (see libs/terrain_io).

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace helisim::terrain {

/// Triangles in NED coordinates [m]: x north, y east, z down (a ground 2 m high has z = -2).
struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices_ned_m;
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

/// A regular grid of terrain heights (up, metres): height_up_m[row * columns + column] at
/// north = origin_north_m + row * spacing_m, east = origin_east_m + column * spacing_m.
struct Heightmap {
  int rows = 0, columns = 0;
  double spacing_m = 1.0;
  double origin_north_m = 0.0, origin_east_m = 0.0;
  std::vector<double> height_up_m;
};

/// Empty when the mesh can be ray cast: at least one triangle, finite vertices, indices in range, not all degenerate.
std::string check_mesh(const TriangleMesh& mesh);

/// Empty when the grid is usable: at least 2 x 2 samples, positive finite spacing, every height finite
/// (the message names the first bad sample by row and column).
std::string check_heightmap(const Heightmap& map);

/// Two triangles per grid cell, split along the same diagonal everywhere (bilinear surfaces become planar pieces).
TriangleMesh heightmap_to_mesh(const Heightmap& map);

/// Axis-aligned bounds of the vertices, NED [m].
struct Bounds {
  Eigen::Vector3d min_ned_m = Eigen::Vector3d::Zero(), max_ned_m = Eigen::Vector3d::Zero();
  bool contains_horizontal(const Eigen::Vector3d& p_ned_m) const {
    return p_ned_m.x() >= min_ned_m.x() && p_ned_m.x() <= max_ned_m.x() && p_ned_m.y() >= min_ned_m.y() &&
           p_ned_m.y() <= max_ned_m.y();
  }
};
Bounds mesh_bounds(const TriangleMesh& mesh);

/// Built-in terrains, spec "builtin:NAME" or "builtin:NAME:key=value,key=value". Heights h are up, north n, east e,
/// all square, centred on the origin, half-size `extent_m` (default 50 m):
///   flat   h = height_m                                              (height_m = 0)
///   slope  h = grade * n                                             (grade = 0.2, rising to the north)
///   hills  h = amplitude_m sin(2 pi n / wavelength_m) cos(2 pi e / wavelength_m)
///                                                                   (amplitude_m = 2, wavelength_m = 40, spacing_m = 0.5)
///   steps  h = step_m * floor(n / width_m), vertical risers         (step_m = 0.5, width_m = 5)
/// flat, slope and steps are exact meshes; hills is a grid of spacing_m (interpolation error A (2 pi/L)^2 s^2 / 8,
/// 1.5 mm at the defaults).
struct BuiltinTerrain {
  std::string name;
  double extent_m = 50.0;
  double height_m = 0.0;
  double grade = 0.2;
  double amplitude_m = 2.0, wavelength_m = 40.0, spacing_m = 0.5;
  double step_m = 0.5, width_m = 5.0;
  /// The analytic height (up) of the surface at (north, east), for tests and cross-checks.
  double height_up_m(double north_m, double east_m) const;
};

/// True when `spec` starts with "builtin:".
bool is_builtin_spec(const std::string& spec);

/// Parses a builtin spec; empty string on success, otherwise the reason (unknown name or key, bad value).
std::string parse_builtin(const std::string& spec, BuiltinTerrain& out);

/// The mesh of a built-in terrain.
TriangleMesh builtin_mesh(const BuiltinTerrain& terrain);

}  // namespace helisim::terrain
