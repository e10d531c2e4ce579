#pragma once
/// @file terrain.hpp
/// One ray query over terrain with two backends: Embree 3 over triangle meshes (single rays with rtcIntersect1,
/// bundles with the 16-wide packet rtcIntersect16) and OctoMap's OcTree::castRay over occupancy maps. A mesh can be
/// converted to an occupancy map so both backends run on the same terrain. Everything NED, metres.

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <string>

#include "helisim/terrain/mesh.hpp"

namespace octomap {
class OcTree;
}

namespace helisim::terrain {

/// The nearest surface along a ray.
struct RayHit {
  bool hit = false;
  double distance_m = std::numeric_limits<double>::quiet_NaN();  ///< along the unit direction from the origin
  Eigen::Vector3d normal_ned = Eigen::Vector3d::Zero();           ///< unit, facing the ray origin
};

/// The query interface. Implementations are immutable after construction and safe to query from one thread;
/// no query allocates.
class Terrain {
 public:
  virtual ~Terrain() = default;
  /// Nearest hit of origin + t d for 0 < t <= max_range_m; `direction_ned` must be a unit vector.
  virtual RayHit cast(const Eigen::Vector3d& origin_ned_m, const Eigen::Vector3d& direction_ned,
                      double max_range_m) const = 0;
  /// `count` rays from one origin (a sonar cone); Embree traces them 16 at a time with rtcIntersect16.
  virtual void cast_bundle(const Eigen::Vector3d& origin_ned_m, const Eigen::Vector3d* directions_ned, int count,
                           double max_range_m, RayHit* hits) const;
  /// Bounds of the terrain: a query origin outside them horizontally gets an invalid reading.
  virtual const Bounds& bounds() const = 0;
  virtual const char* backend() const = 0;
  /// Map resolution [m]: 0 for exact geometry (Embree), the voxel size for occupancy maps.
  virtual double resolution_m() const = 0;
};

/// Height above the terrain straight down (NED +z) from a point.
struct HeightReading {
  bool valid = false;
  double height_m = std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d normal_ned = Eigen::Vector3d::Zero();
};
/// Invalid when the point is outside the terrain's horizontal bounds, non-finite, or nothing is within max_range_m.
HeightReading height_above_terrain(const Terrain& terrain, const Eigen::Vector3d& point_ned_m, double max_range_m);

/// Embree 3 over a triangle mesh (the scene is built with RTC_SCENE_FLAG_ROBUST so rays along shared edges and
/// vertices of a grid do not slip through). Throws std::invalid_argument when check_mesh fails.
std::unique_ptr<Terrain> make_embree_terrain(const TriangleMesh& mesh);

/// OctoMap over an occupancy tree stored z up: x north, y east, z up [m] (shared: several terrains may read one tree). Cells in the tree's occupied state
/// stop a ray; unknown and free cells do not. The range of a hit is where the ray enters the occupied voxel.
std::unique_ptr<Terrain> make_octomap_terrain(std::shared_ptr<const octomap::OcTree> tree);

/// Mesh -> occupancy, stored z up (x north, y east, z = -NED z) as OctoMap files are. A voxel column at each (north, east) voxel centre is filled from the mesh's topmost surface
/// (found by casting the mesh with Embree straight down) to one voxel below the deepest surface of its four
/// neighbours, so the shell is closed against OctoMap's 3-D DDA; a voxel is occupied when its centre lies below the
/// surface. The surface is thereby quantized to within resolution_m / 2 vertically plus the surface's change over
/// half a voxel. Only the top surface of each column is kept (no overhangs). Throws std::invalid_argument on a bad
/// mesh or resolution.
std::shared_ptr<octomap::OcTree> mesh_to_octree(const TriangleMesh& mesh, double resolution_m);

}  // namespace helisim::terrain
