// OctoMap backend (OcTree::castRay) and the mesh -> occupancy conversion.
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "helisim/terrain/terrain.hpp"

namespace helisim::terrain {
namespace {

class OctomapTerrain final : public Terrain {
 public:
  explicit OctomapTerrain(std::shared_ptr<const octomap::OcTree> tree) : tree_(std::move(tree)) {
    if (!tree_) throw std::invalid_argument("OctoMap terrain: no tree");
    resolution_m_ = tree_->getResolution();
    double x0, y0, z0, x1, y1, z1;
    tree_->getMetricMin(x0, y0, z0);
    tree_->getMetricMax(x1, y1, z1);
    // Trees are stored z up (as OctoMap files and octovis expect); NED is z down.
    bounds_.min_ned_m = {x0, y0, -z1};
    bounds_.max_ned_m = {x1, y1, -z0};
    // The tree's key space spans +-2^15 voxels around the origin; castRay refuses origins beyond it.
    key_limit_m_ = 32767.0 * resolution_m_;
  }

  RayHit cast(const Eigen::Vector3d& o_ned, const Eigen::Vector3d& d_ned, double max_range_m) const override {
    RayHit out;
    const Eigen::Vector3d o(o_ned.x(), o_ned.y(), -o_ned.z()), d(d_ned.x(), d_ned.y(), -d_ned.z());
    if (!o.allFinite() || !d.allFinite() || !(max_range_m > 0.0) || o.cwiseAbs().maxCoeff() >= key_limit_m_ ||
        tree_->size() == 0)
      return out;
    const octomap::point3d origin(static_cast<float>(o.x()), static_cast<float>(o.y()), static_cast<float>(o.z()));
    const octomap::point3d direction(static_cast<float>(d.x()), static_cast<float>(d.y()), static_cast<float>(d.z()));
    octomap::point3d end;
    // Unknown cells (everything off the surface shell) are passed through; only occupied cells stop the ray.
    if (!tree_->castRay(origin, direction, end, /*ignoreUnknownCells=*/true, max_range_m)) return out;
    // castRay returns the centre of the hit voxel; the range is where the ray enters that voxel (slab method).
    const Eigen::Vector3d c(end.x(), end.y(), end.z());
    const double h = 0.5 * resolution_m_;
    double t_enter = -std::numeric_limits<double>::infinity();
    int axis = 2;
    for (int k = 0; k < 3; ++k) {
      if (std::abs(d[k]) < 1e-12) continue;
      const double t1 = (c[k] - h - o[k]) / d[k], t2 = (c[k] + h - o[k]) / d[k];
      const double tn = std::min(t1, t2);
      if (tn > t_enter) {
        t_enter = tn;
        axis = k;
      }
    }
    const double t = std::max(0.0, t_enter);
    if (t > max_range_m) return out;
    out.hit = true;
    out.distance_m = t;
    out.normal_ned = Eigen::Vector3d::Zero();
    out.normal_ned[axis] = d[axis] > 0.0 ? -1.0 : 1.0;  // the face the ray entered through (z up)
    out.normal_ned.z() = -out.normal_ned.z();
    return out;
  }

  const Bounds& bounds() const override { return bounds_; }
  const char* backend() const override { return "octomap"; }
  double resolution_m() const override { return resolution_m_; }

 private:
  std::shared_ptr<const octomap::OcTree> tree_;
  Bounds bounds_;
  double resolution_m_ = 0.0, key_limit_m_ = 0.0;
};

}  // namespace

std::unique_ptr<Terrain> make_octomap_terrain(std::shared_ptr<const octomap::OcTree> tree) {
  return std::make_unique<OctomapTerrain>(std::move(tree));
}

std::shared_ptr<octomap::OcTree> mesh_to_octree(const TriangleMesh& mesh, double res) {
  if (!(res >= 0.01) || !(res <= 10.0)) throw std::invalid_argument("occupancy resolution must be in [0.01, 10] m");
  const auto surface = make_embree_terrain(mesh);  // throws on a bad mesh
  const Bounds b = surface->bounds();
  // Voxel centres sit at (i + 0.5) res, as OctoMap's keys put them.
  const long i0 = static_cast<long>(std::floor(b.min_ned_m.x() / res)), i1 = static_cast<long>(std::ceil(b.max_ned_m.x() / res));
  const long j0 = static_cast<long>(std::floor(b.min_ned_m.y() / res)), j1 = static_cast<long>(std::ceil(b.max_ned_m.y() / res));
  const long nx = i1 - i0, ny = j1 - j0;
  if (nx <= 0 || ny <= 0 || static_cast<double>(nx) * ny > 2.5e7)
    throw std::invalid_argument("occupancy conversion: " + std::to_string(nx) + " x " + std::to_string(ny) +
                                " columns (more than 25 million; use a coarser resolution)");
  if (std::max(b.max_ned_m.cwiseAbs().maxCoeff(), b.min_ned_m.cwiseAbs().maxCoeff()) >= 32000.0 * res)
    throw std::invalid_argument("occupancy conversion: the terrain is beyond OctoMap's key range at this resolution");
  // Topmost surface of each column (NED z, down), NaN where the mesh has nothing; the tree is z up.
  const double top = b.min_ned_m.z() - 1.0, depth = b.max_ned_m.z() - b.min_ned_m.z() + 2.0;
  std::vector<double> s(static_cast<std::size_t>(nx * ny), std::numeric_limits<double>::quiet_NaN());
  for (long i = 0; i < nx; ++i)
    for (long j = 0; j < ny; ++j) {
      const RayHit h = surface->cast({(i0 + i + 0.5) * res, (j0 + j + 0.5) * res, top}, Eigen::Vector3d::UnitZ(), depth);
      if (h.hit) s[i * ny + j] = top + h.distance_m;
    }
  auto tree = std::make_shared<octomap::OcTree>(res);
  const float occupied = tree->getClampingThresMaxLog();
  for (long i = 0; i < nx; ++i)
    for (long j = 0; j < ny; ++j) {
      const double here = s[i * ny + j];
      if (std::isnan(here)) continue;
      double deepest = here;  // NED z of the lowest neighbouring surface
      const long nb[4][2] = {{i - 1, j}, {i + 1, j}, {i, j - 1}, {i, j + 1}};
      for (const auto& n : nb)
        if (n[0] >= 0 && n[0] < nx && n[1] >= 0 && n[1] < ny && !std::isnan(s[n[0] * ny + n[1]]))
          deepest = std::max(deepest, s[n[0] * ny + n[1]]);
      // Occupied: voxel centre (k + 0.5) res (z up) at or below the surface, down to one voxel below the lowest
      // neighbour.
      const long k_top = static_cast<long>(std::floor(-here / res - 0.5));
      const long k_bottom = static_cast<long>(std::floor(-deepest / res - 0.5)) - 1;
      for (long k = k_bottom; k <= k_top; ++k) {
        const octomap::point3d c(static_cast<float>((i0 + i + 0.5) * res), static_cast<float>((j0 + j + 0.5) * res),
                                 static_cast<float>((k + 0.5) * res));
        tree->setNodeValue(c, occupied, /*lazy_eval=*/true);
      }
    }
  tree->updateInnerOccupancy();
  tree->prune();
  return tree;
}

}  // namespace helisim::terrain
