// Embree 3 backend: one static scene of one triangle geometry; rtcIntersect1 per ray, rtcIntersect16 per bundle.
#include <embree3/rtcore.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "helisim/terrain/terrain.hpp"

namespace helisim::terrain {
namespace {

class EmbreeTerrain final : public Terrain {
 public:
  explicit EmbreeTerrain(const TriangleMesh& mesh) : bounds_(mesh_bounds(mesh)) {
    if (const std::string e = check_mesh(mesh); !e.empty()) throw std::invalid_argument(e);
    // One build thread: the machine's cores belong to the other services of a run.
    device_ = rtcNewDevice("threads=1");
    if (!device_) throw std::runtime_error("Embree: rtcNewDevice failed");
    scene_ = rtcNewScene(device_);
    rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);
    RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), mesh.vertices_ned_m.size()));
    for (std::size_t i = 0; i < mesh.vertices_ned_m.size(); ++i)
      for (int k = 0; k < 3; ++k) v[3 * i + k] = mesh.vertices_ned_m[i][k];
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               3 * sizeof(unsigned), mesh.triangles.size()));
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
      for (int k = 0; k < 3; ++k) idx[3 * t + k] = mesh.triangles[t][k];
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene_, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene_);
    if (rtcGetDeviceError(device_) != RTC_ERROR_NONE) throw std::runtime_error("Embree: scene build failed");
  }
  ~EmbreeTerrain() override {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
  }
  EmbreeTerrain(const EmbreeTerrain&) = delete;
  EmbreeTerrain& operator=(const EmbreeTerrain&) = delete;

  RayHit cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double max_range_m) const override {
    RayHit out;
    if (!o.allFinite() || !d.allFinite() || !(max_range_m > 0.0)) return out;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray.org_x = static_cast<float>(o.x());
    rh.ray.org_y = static_cast<float>(o.y());
    rh.ray.org_z = static_cast<float>(o.z());
    rh.ray.dir_x = static_cast<float>(d.x());
    rh.ray.dir_y = static_cast<float>(d.y());
    rh.ray.dir_z = static_cast<float>(d.z());
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = static_cast<float>(max_range_m);
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.flags = 0;
    rh.ray.time = 0.0f;
    rh.ray.id = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
    out.hit = true;
    out.distance_m = rh.ray.tfar;
    out.normal_ned = facing(Eigen::Vector3d(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z), d);
    return out;
  }

  void cast_bundle(const Eigen::Vector3d& o, const Eigen::Vector3d* dirs, int count, double max_range_m,
                   RayHit* hits) const override {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;  // the rays of a cone share the origin
    const bool usable = o.allFinite() && max_range_m > 0.0;
    for (int base = 0; base < count; base += 16) {
      alignas(64) RTCRayHit16 rh;
      alignas(64) int valid[16];
      const int n = std::min(16, count - base);
      for (int i = 0; i < 16; ++i) {
        const bool on = i < n && usable && dirs[base + i].allFinite();
        valid[i] = on ? -1 : 0;
        const Eigen::Vector3d& d = i < n ? dirs[base + i] : dirs[base];
        rh.ray.org_x[i] = static_cast<float>(o.x());
        rh.ray.org_y[i] = static_cast<float>(o.y());
        rh.ray.org_z[i] = static_cast<float>(o.z());
        rh.ray.dir_x[i] = static_cast<float>(d.x());
        rh.ray.dir_y[i] = static_cast<float>(d.y());
        rh.ray.dir_z[i] = static_cast<float>(d.z());
        rh.ray.tnear[i] = 0.0f;
        rh.ray.tfar[i] = static_cast<float>(max_range_m);
        rh.ray.mask[i] = 0xFFFFFFFFu;
        rh.ray.flags[i] = 0;
        rh.ray.time[i] = 0.0f;
        rh.ray.id[i] = static_cast<unsigned>(i);
        rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect16(valid, scene_, &context, &rh);
      for (int i = 0; i < n; ++i) {
        RayHit& h = hits[base + i];
        h = RayHit{};
        if (valid[i] == 0 || rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) continue;
        h.hit = true;
        h.distance_m = rh.ray.tfar[i];
        h.normal_ned = facing(Eigen::Vector3d(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]), dirs[base + i]);
      }
    }
  }

  const Bounds& bounds() const override { return bounds_; }
  const char* backend() const override { return "embree"; }
  double resolution_m() const override { return 0.0; }

 private:
  /// Embree's geometric normal is unnormalized and follows the winding; turn it towards the ray origin.
  static Eigen::Vector3d facing(Eigen::Vector3d n, const Eigen::Vector3d& d) {
    const double len = n.norm();
    if (len > 0.0) n /= len;
    return n.dot(d) > 0.0 ? -n : n;
  }
  Bounds bounds_;
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

}  // namespace

std::unique_ptr<Terrain> make_embree_terrain(const TriangleMesh& mesh) { return std::make_unique<EmbreeTerrain>(mesh); }

void Terrain::cast_bundle(const Eigen::Vector3d& o, const Eigen::Vector3d* dirs, int count, double max_range_m,
                          RayHit* hits) const {
  for (int i = 0; i < count; ++i) hits[i] = cast(o, dirs[i], max_range_m);
}

HeightReading height_above_terrain(const Terrain& terrain, const Eigen::Vector3d& p, double max_range_m) {
  HeightReading out;
  if (!p.allFinite() || !terrain.bounds().contains_horizontal(p)) return out;
  const RayHit h = terrain.cast(p, Eigen::Vector3d::UnitZ(), max_range_m);
  if (!h.hit) return out;
  out.valid = true;
  out.height_m = h.distance_m;
  out.normal_ned = h.normal_ned;
  return out;
}

}  // namespace helisim::terrain
