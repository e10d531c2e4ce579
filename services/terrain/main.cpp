// helisim-terrain: height above terrain and the R-50's 8 ultrasonic ranging channels over flat ground at NED z = 0.
// The terrain issue brings OctoMap and Embree terrains behind the same topic.
#include <Eigen/Geometry>
#include <limits>

#include "service.hpp"

namespace {

/// Channel directions in body axes: straight down, four 30-degree tilted down (fore, aft, left, right), and three
/// horizontal (fore, left, right), as an 8-channel ring on the R-50.
const Eigen::Vector3d kBeams[8] = {
    {0.0, 0.0, 1.0},         {0.5, 0.0, 0.8660254},   {-0.5, 0.0, 0.8660254}, {0.0, -0.5, 0.8660254},
    {0.0, 0.5, 0.8660254},   {1.0, 0.0, 0.0},         {0.0, -1.0, 0.0},       {0.0, 1.0, 0.0}};
constexpr double kMinRange_m = 0.15, kMaxRange_m = 15.0;

}  // namespace

int main(int argc, char** argv) {
  using namespace helisim::runtime;
  CLI::App app{"helisim-terrain: height above terrain and 8-channel ranging over flat ground"};
  ServiceOptions o;
  add_service_options(app, o);
  return service_main("helisim-terrain", app, argc, argv, [&] {
    const helisim::dds::Participant p(o.domain);
    const Topics t(p);
    const helisim::dds::Reader<helisim_msg_VehicleTruth> truth(p, t.truth, t.qos.stream);
    const helisim::dds::Writer<helisim_msg_Ranging> out(p, t.ranging, t.qos.stream);
    auto stats = react(o, helisim_msg_SERVICE_TERRAIN, p, t, truth, out,
                       [](const helisim_msg_VehicleTruth& s, helisim_msg_Ranging& r) {
                         r.stamp = s.stamp;
                         r.stamp.frame_id = helisim_msg_FRAME_BODY;
                         const double down = s.position_ned_m[2];
                         r.height_agl_m = -down;
                         const Eigen::Quaterniond q(s.quaternion_wxyz[0], s.quaternion_wxyz[1], s.quaternion_wxyz[2],
                                                    s.quaternion_wxyz[3]);  // body from NED
                         for (int i = 0; i < 8; ++i) {
                           // A beam d (NED) from the CG meets the ground z = 0 at range -down / d_z.
                           const Eigen::Vector3d d = q.conjugate() * kBeams[i];
                           const double range = d.z() > 1e-9 ? -down / d.z() : std::numeric_limits<double>::infinity();
                           r.valid[i] = range >= kMinRange_m && range <= kMaxRange_m;
                           r.range_m[i] = r.valid[i] ? range : std::numeric_limits<double>::quiet_NaN();
                         }
                         return true;
                       });
    stats["service"] = "terrain";
    write_summary(o.summary_path, stats);
    return stats["completed"].get<bool>() ? 0 : 4;
  });
}
