#include "helisim/terrain/mesh.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include "helisim/flight_model/constants.hpp"

namespace helisim::terrain {

std::string check_mesh(const TriangleMesh& mesh) {
  if (mesh.triangles.empty()) return "mesh has no triangles";
  for (std::size_t i = 0; i < mesh.vertices_ned_m.size(); ++i)
    if (!mesh.vertices_ned_m[i].allFinite()) return "vertex " + std::to_string(i + 1) + " is not finite";
  bool any_area = false;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    for (auto v : tri)
      if (v >= mesh.vertices_ned_m.size())
        return "triangle " + std::to_string(t + 1) + " refers to vertex " + std::to_string(v + 1) + " of " +
               std::to_string(mesh.vertices_ned_m.size());
    const Eigen::Vector3f a = mesh.vertices_ned_m[tri[1]] - mesh.vertices_ned_m[tri[0]];
    const Eigen::Vector3f b = mesh.vertices_ned_m[tri[2]] - mesh.vertices_ned_m[tri[0]];
    if (a.cross(b).norm() > 0.0f) any_area = true;
  }
  if (!any_area) return "every triangle of the mesh is degenerate (zero area)";
  return "";
}

std::string check_heightmap(const Heightmap& map) {
  if (map.rows < 2 || map.columns < 2) return "heightmap needs at least 2 x 2 samples";
  if (!(map.spacing_m > 0.0) || !std::isfinite(map.spacing_m)) return "heightmap spacing must be positive and finite";
  if (map.height_up_m.size() != static_cast<std::size_t>(map.rows) * map.columns) return "heightmap size mismatch";
  for (int r = 0; r < map.rows; ++r)
    for (int c = 0; c < map.columns; ++c)
      if (!std::isfinite(map.height_up_m[static_cast<std::size_t>(r) * map.columns + c]))
        return "height at row " + std::to_string(r + 1) + ", column " + std::to_string(c + 1) + " is not finite";
  return "";
}

TriangleMesh heightmap_to_mesh(const Heightmap& map) {
  TriangleMesh mesh;
  mesh.vertices_ned_m.reserve(static_cast<std::size_t>(map.rows) * map.columns);
  for (int r = 0; r < map.rows; ++r)
    for (int c = 0; c < map.columns; ++c)
      mesh.vertices_ned_m.emplace_back(static_cast<float>(map.origin_north_m + r * map.spacing_m),
                                       static_cast<float>(map.origin_east_m + c * map.spacing_m),
                                       static_cast<float>(-map.height_up_m[static_cast<std::size_t>(r) * map.columns + c]));
  for (int r = 0; r + 1 < map.rows; ++r)
    for (int c = 0; c + 1 < map.columns; ++c) {
      const std::uint32_t i00 = r * map.columns + c, i01 = i00 + 1, i10 = i00 + map.columns, i11 = i10 + 1;
      mesh.triangles.push_back({i00, i10, i11});
      mesh.triangles.push_back({i00, i11, i01});
    }
  return mesh;
}

Bounds mesh_bounds(const TriangleMesh& mesh) {
  Bounds b;
  if (mesh.vertices_ned_m.empty()) return b;
  b.min_ned_m = b.max_ned_m = mesh.vertices_ned_m[0].cast<double>();
  for (const auto& v : mesh.vertices_ned_m) {
    b.min_ned_m = b.min_ned_m.cwiseMin(v.cast<double>());
    b.max_ned_m = b.max_ned_m.cwiseMax(v.cast<double>());
  }
  return b;
}

double BuiltinTerrain::height_up_m(double n, double e) const {
  if (name == "flat") return height_m;
  if (name == "slope") return grade * n;
  if (name == "hills") return amplitude_m * std::sin(kTwoPi * n / wavelength_m) * std::cos(kTwoPi * e / wavelength_m);
  if (name == "steps") return step_m * std::floor(n / width_m);
  return 0.0;
}

bool is_builtin_spec(const std::string& spec) { return spec.rfind("builtin:", 0) == 0; }

std::string parse_builtin(const std::string& spec, BuiltinTerrain& out) {
  if (!is_builtin_spec(spec)) return "not a builtin terrain spec: " + spec;
  std::string rest = spec.substr(8);
  const auto colon = rest.find(':');
  BuiltinTerrain t;
  t.name = rest.substr(0, colon);
  if (t.name != "flat" && t.name != "slope" && t.name != "hills" && t.name != "steps")
    return "unknown builtin terrain '" + t.name + "' (flat, slope, hills, steps)";
  if (colon != std::string::npos) {
    std::stringstream list(rest.substr(colon + 1));
    std::string item;
    while (std::getline(list, item, ',')) {
      const auto eq = item.find('=');
      if (eq == std::string::npos) return "builtin terrain parameter '" + item + "': expected key=value";
      const std::string key = item.substr(0, eq), text = item.substr(eq + 1);
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0' || !std::isfinite(v))
        return "builtin terrain parameter '" + key + "': '" + text + "' is not a finite number";
      double* slot = key == "extent_m"      ? &t.extent_m
                     : key == "height_m"    ? &t.height_m
                     : key == "grade"       ? &t.grade
                     : key == "amplitude_m" ? &t.amplitude_m
                     : key == "wavelength_m" ? &t.wavelength_m
                     : key == "spacing_m"   ? &t.spacing_m
                     : key == "step_m"      ? &t.step_m
                     : key == "width_m"     ? &t.width_m
                                            : nullptr;
      if (!slot) return "builtin terrain parameter '" + key + "' is unknown";
      *slot = v;
    }
  }
  if (!(t.extent_m > 0.0) || t.extent_m > 5000.0) return "builtin terrain extent_m must be in (0, 5000]";
  if (!(t.wavelength_m > 0.0)) return "builtin terrain wavelength_m must be positive";
  if (!(t.spacing_m > 0.0) || t.extent_m / t.spacing_m > 2000.0)
    return "builtin terrain spacing_m must be positive and at most 4000 cells across";
  if (!(t.width_m > 0.0) || t.extent_m / t.width_m > 2000.0) return "builtin terrain width_m must be positive";
  out = t;
  return "";
}

namespace {
void add_quad(TriangleMesh& m, const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
              const Eigen::Vector3f& d) {
  const auto i = static_cast<std::uint32_t>(m.vertices_ned_m.size());
  m.vertices_ned_m.insert(m.vertices_ned_m.end(), {a, b, c, d});
  m.triangles.push_back({i, i + 1, i + 2});
  m.triangles.push_back({i, i + 2, i + 3});
}
}  // namespace

TriangleMesh builtin_mesh(const BuiltinTerrain& t) {
  const double x = t.extent_m;
  const auto v = [](double n, double e, double up) {
    return Eigen::Vector3f(static_cast<float>(n), static_cast<float>(e), static_cast<float>(-up));
  };
  TriangleMesh mesh;
  if (t.name == "flat" || t.name == "slope") {
    add_quad(mesh, v(-x, -x, t.height_up_m(-x, -x)), v(x, -x, t.height_up_m(x, -x)), v(x, x, t.height_up_m(x, x)),
             v(-x, x, t.height_up_m(-x, x)));
  } else if (t.name == "hills") {
    Heightmap map;
    map.columns = map.rows = static_cast<int>(std::ceil(2.0 * x / t.spacing_m)) + 1;
    map.spacing_m = 2.0 * x / (map.rows - 1);
    map.origin_north_m = map.origin_east_m = -x;
    map.height_up_m.resize(static_cast<std::size_t>(map.rows) * map.columns);
    for (int r = 0; r < map.rows; ++r)
      for (int c = 0; c < map.columns; ++c)
        map.height_up_m[static_cast<std::size_t>(r) * map.columns + c] =
            t.height_up_m(-x + r * map.spacing_m, -x + c * map.spacing_m);
    mesh = heightmap_to_mesh(map);
  } else if (t.name == "steps") {
    // Treads between the risers at n = k width, each riser a vertical quad.
    const long first = static_cast<long>(std::floor(-x / t.width_m)), last = static_cast<long>(std::floor(x / t.width_m));
    for (long k = first; k <= last; ++k) {
      const double n0 = std::max(-x, k * t.width_m), n1 = std::min(x, (k + 1) * t.width_m), h = k * t.step_m;
      if (n1 > n0) add_quad(mesh, v(n0, -x, h), v(n1, -x, h), v(n1, x, h), v(n0, x, h));
      if (k > first) add_quad(mesh, v(n0, -x, h - t.step_m), v(n0, -x, h), v(n0, x, h), v(n0, x, h - t.step_m));
    }
  }
  return mesh;
}

}  // namespace helisim::terrain
