#pragma once
/// @file terrain_io.hpp
/// Terrain files and spec strings (the file I/O kept out of libs/terrain). A spec is one of
///   builtin:NAME[:key=value,...]   procedural (mesh.hpp)
///   PATH.obj | PATH.stl            triangle mesh, vertices x north, y east, z up [m] (Wavefront OBJ v/f; STL ASCII or binary)
///   PATH.csv                       heightmap grid: one row of comma-separated heights (up, m) per north index, optional
///                                  header lines "# spacing_m = S", "# origin_north_m = N", "# origin_east_m = E"
///   PATH.pgm[:spacing_m=S,height_m=H]  heightmap image (P2 or P5, 8 or 16 bit): height = H * value / maxval (default
///                                  H = 10 m), pixel row r = north index, column = east index, spacing S (1 m), centred
///   PATH.bt | PATH.ot              OctoMap occupancy tree (binary or full), x north, y east, z up
/// Errors throw TerrainInputError with the file, line or key, and the reason.

#include <memory>
#include <stdexcept>
#include <string>

#include "helisim/terrain/mesh.hpp"
#include "helisim/terrain/terrain.hpp"

namespace helisim::terrain {

struct TerrainInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Geometry as loaded: a mesh (meshes, heightmaps, builtins) or an occupancy tree (OctoMap files).
struct TerrainSource {
  std::string spec;
  TriangleMesh mesh;
  std::shared_ptr<octomap::OcTree> octree;
};

enum class Backend { kEmbree, kOctomap };
/// "embree" or "octomap"; throws TerrainInputError otherwise.
Backend parse_backend(const std::string& name);

TerrainSource load_terrain_source(const std::string& spec);

/// Ray-casting terrain on the chosen backend: a mesh goes to Embree directly or to OctoMap through mesh_to_octree at
/// `octomap_resolution_m`; an occupancy tree goes to OctoMap only (Embree of an OctoMap file is an error).
std::unique_ptr<Terrain> make_terrain(const TerrainSource& source, Backend backend, double octomap_resolution_m = 0.1);

/// load_terrain_source then make_terrain.
std::unique_ptr<Terrain> load_terrain(const std::string& spec, Backend backend, double octomap_resolution_m = 0.1);

/// Parsers on text already read (`name` appears in the messages).
TriangleMesh parse_obj(const std::string& text, const std::string& name);
TriangleMesh parse_stl(const std::string& bytes, const std::string& name);
Heightmap parse_heightmap_csv(const std::string& text, const std::string& name);
Heightmap parse_pgm(const std::string& bytes, const std::string& name, double spacing_m, double height_range_m);

}  // namespace helisim::terrain
