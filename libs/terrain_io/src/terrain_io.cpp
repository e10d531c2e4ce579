#include "helisim/terrain_io/terrain_io.hpp"

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace helisim::terrain {
namespace {

std::string read_whole_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw TerrainInputError(path + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string lower_extension(const std::string& path) {
  const auto dot = path.find_last_of('.'), slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && slash > dot)) return "";
  std::string e = path.substr(dot + 1);
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

[[noreturn]] void fail(const std::string& name, int line, const std::string& reason) {
  throw TerrainInputError(name + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " + reason);
}

bool parse_double(const std::string& text, double& v) {
  const char* begin = text.c_str();
  while (*begin == ' ' || *begin == '\t') ++begin;
  char* end = nullptr;
  v = std::strtod(begin, &end);
  if (end == begin) return false;
  while (*end == ' ' || *end == '\t' || *end == '\r') ++end;
  return *end == '\0';
}

/// Vertex from file axes (x north, y east, z up) to NED.
Eigen::Vector3f to_ned(double n, double e, double up) {
  return {static_cast<float>(n), static_cast<float>(e), static_cast<float>(-up)};
}

void check_loaded_mesh(const TriangleMesh& mesh, const std::string& name) {
  if (const std::string e = check_mesh(mesh); !e.empty()) fail(name, 0, e);
}

/// Walks OctoMap's node stream without building it, so that corrupt data cannot drive OctoMap's unbounded recursive
/// readers (which overflow the stack on cyclic-looking bit patterns): depth <= 16, every byte present, no trailing
/// bytes. Returns the node count, or throws with the reason.
///   .bt (OccupancyOcTreeBase::readBinaryNode): per node two bytes, 2 bits per child (bit 2i, 2i+1):
///       10 free leaf, 01 occupied leaf, 11 inner (its node follows, depth first, in child order), 00 none.
///   .ot (OcTreeBaseImpl::readNodesRecurs): per node a float log-odds, then one byte with a bit per existing child.
struct NodeWalk {
  const std::string& data;
  std::size_t at;
  const std::string& path;
  bool binary;
  unsigned long long nodes = 1;  // the root
  void node(int depth) {
    if (binary) {
      if (at + 2 > data.size()) fail(path, 0, "corrupt OctoMap tree: node data truncated at byte " + std::to_string(at));
      const auto lo = static_cast<unsigned char>(data[at]), hi = static_cast<unsigned char>(data[at + 1]);
      at += 2;
      bool inner[8];
      for (int i = 0; i < 8; ++i) {
        const unsigned bits = ((i < 4 ? lo : hi) >> (2 * (i % 4))) & 3u;
        inner[i] = bits == 3u;
        if (bits != 0u) ++nodes;
        if (inner[i] && depth + 1 >= 16) fail(path, 0, "corrupt OctoMap tree: deeper than 16 levels");
      }
      for (int i = 0; i < 8; ++i)
        if (inner[i]) node(depth + 1);
    } else {
      if (at + 5 > data.size()) fail(path, 0, "corrupt OctoMap tree: node data truncated at byte " + std::to_string(at));
      float value;
      std::memcpy(&value, data.data() + at, 4);
      if (!std::isfinite(value)) fail(path, 0, "corrupt OctoMap tree: non-finite occupancy at byte " + std::to_string(at));
      const auto children = static_cast<unsigned char>(data[at + 4]);
      at += 5;
      if (children != 0 && depth >= 16) fail(path, 0, "corrupt OctoMap tree: deeper than 16 levels");
      for (int i = 0; i < 8; ++i)
        if (children & (1u << i)) {
          ++nodes;
          node(depth + 1);
        }
    }
  }
};

std::shared_ptr<octomap::OcTree> read_octree(const std::string& path, const std::string& ext) {
  const std::string bytes = read_whole_file(path);
  const std::string magic = ext == "bt" ? "# Octomap OcTree binary file" : "# Octomap OcTree file";
  if (bytes.compare(0, magic.size(), magic) != 0) fail(path, 1, "not an OctoMap ." + ext + " file (expected '" + magic + "')");
  // Header lines up to "data", then the node stream: checked before OctoMap reads it.
  const auto data_at = bytes.find("\ndata\n");
  if (data_at == std::string::npos) fail(path, 0, "OctoMap header has no 'data' line");
  {
    std::istringstream header(bytes.substr(0, data_at));
    std::string line, id;
    unsigned long long size = 0;
    double res = 0.0;
    bool have_size = false, have_res = false;
    int number = 0;
    while (std::getline(header, line)) {
      ++number;
      std::istringstream ls(line);
      std::string key;
      if (!(ls >> key) || key[0] == '#') continue;
      if (key == "id") ls >> id;
      else if (key == "size") have_size = static_cast<bool>(ls >> size);
      else if (key == "res") have_res = static_cast<bool>(ls >> res);
      else fail(path, number, "unknown OctoMap header line '" + key + "'");
    }
    if (id != "OcTree") fail(path, 0, "OctoMap tree of type '" + id + "', expected OcTree");
    if (!have_size || !have_res) fail(path, 0, "OctoMap header needs 'size' and 'res' lines");
    if (!(res > 0.0) || !std::isfinite(res)) fail(path, 0, "OctoMap resolution must be positive");
    if (size == 0) fail(path, 0, "the occupancy tree is empty");
    NodeWalk walk{bytes, data_at + 6, path, ext == "bt"};
    walk.node(0);
    if (walk.at != bytes.size())
      fail(path, 0, "corrupt OctoMap tree: " + std::to_string(bytes.size() - walk.at) + " bytes after the last node");
    if (walk.nodes != size)
      fail(path, 0, "corrupt OctoMap tree: header size " + std::to_string(size) + " != " + std::to_string(walk.nodes) +
                        " nodes in the data");
  }
  std::istringstream in(bytes);
  std::shared_ptr<octomap::OcTree> tree;
  if (ext == "bt") {
    tree = std::make_shared<octomap::OcTree>(0.1);
    // readBinary checks the header and that the node count read equals the header's "size".
    if (!tree->readBinary(in)) fail(path, 0, "corrupt OctoMap binary tree (header or node data unreadable, or size mismatch)");
  } else {
    std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(in));
    if (!any) fail(path, 0, "corrupt OctoMap tree (header or node data unreadable)");
    auto* oc = dynamic_cast<octomap::OcTree*>(any.get());
    if (!oc) fail(path, 0, "OctoMap tree of type " + any->getTreeType() + ", expected OcTree");
    any.release();
    tree.reset(oc);
  }
  // The header's node count must match what was read (OcTree::read of .ot files does not check it).
  const auto size_at = bytes.find("\nsize ");
  if (size_at == std::string::npos) fail(path, 0, "OctoMap header has no 'size' line");
  if (std::strtoull(bytes.c_str() + size_at + 6, nullptr, 10) != tree->size())
    fail(path, 0, "corrupt OctoMap tree: header size " + std::to_string(std::strtoull(bytes.c_str() + size_at + 6, nullptr, 10)) +
                      " != " + std::to_string(tree->size()) + " nodes read");
  if (!(tree->getResolution() > 0.0) || !std::isfinite(tree->getResolution())) fail(path, 0, "resolution is not positive");
  if (tree->size() == 0) fail(path, 0, "the occupancy tree is empty");
  return tree;
}

}  // namespace

TriangleMesh parse_obj(const std::string& text, const std::string& name) {
  TriangleMesh mesh;
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    std::istringstream ls(line);
    std::string tag;
    if (!(ls >> tag) || tag[0] == '#') continue;
    if (tag == "v") {
      std::string sx, sy, sz;
      double x, y, z;
      if (!(ls >> sx >> sy >> sz) || !parse_double(sx, x) || !parse_double(sy, y) || !parse_double(sz, z))
        fail(name, number, "vertex needs three numbers");
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) fail(name, number, "vertex is not finite");
      mesh.vertices_ned_m.push_back(to_ned(x, y, z));
    } else if (tag == "f") {
      std::vector<long> idx;
      std::string item;
      while (ls >> item) {
        char* end = nullptr;
        const long i = std::strtol(item.c_str(), &end, 10);  // "i", "i/t", "i/t/n", "i//n"
        if (end == item.c_str() || (*end != '\0' && *end != '/')) fail(name, number, "bad face index '" + item + "'");
        const long n = static_cast<long>(mesh.vertices_ned_m.size());
        const long resolved = i > 0 ? i - 1 : n + i;  // negative indices count back from the last vertex
        if (i == 0 || resolved < 0 || resolved >= n) fail(name, number, "face index " + item + " out of range (" + std::to_string(n) + " vertices so far)");
        idx.push_back(resolved);
      }
      if (idx.size() < 3) fail(name, number, "face needs at least three vertices");
      for (std::size_t k = 1; k + 1 < idx.size(); ++k)  // fan triangulation of polygons
        mesh.triangles.push_back({static_cast<std::uint32_t>(idx[0]), static_cast<std::uint32_t>(idx[k]),
                                  static_cast<std::uint32_t>(idx[k + 1])});
    }
  }
  check_loaded_mesh(mesh, name);
  return mesh;
}

TriangleMesh parse_stl(const std::string& bytes, const std::string& name) {
  TriangleMesh mesh;
  // Binary STL: 80-byte header, uint32 count, 50 bytes per triangle; its size identifies it even when the header
  // starts with "solid".
  if (bytes.size() >= 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, 4);
    if (bytes.size() == 84 + 50ull * count) {
      for (std::uint32_t t = 0; t < count; ++t) {
        const char* p = bytes.data() + 84 + 50ull * t + 12;  // skip the normal
        const auto i = static_cast<std::uint32_t>(mesh.vertices_ned_m.size());
        for (int k = 0; k < 3; ++k) {
          float v[3];
          std::memcpy(v, p + 12 * k, 12);
          if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
            fail(name, 0, "triangle " + std::to_string(t + 1) + " has a non-finite vertex");
          mesh.vertices_ned_m.push_back(to_ned(v[0], v[1], v[2]));
        }
        mesh.triangles.push_back({i, i + 1, i + 2});
      }
      check_loaded_mesh(mesh, name);
      return mesh;
    }
  }
  if (bytes.compare(0, 5, "solid") != 0) fail(name, 0, "neither ASCII STL ('solid') nor binary STL of consistent size");
  std::istringstream in(bytes);
  std::string line;
  int number = 0, in_facet = 0;
  while (std::getline(in, line)) {
    ++number;
    std::istringstream ls(line);
    std::string tag;
    if (!(ls >> tag)) continue;
    if (tag == "vertex") {
      std::string sx, sy, sz;
      double x, y, z;
      if (!(ls >> sx >> sy >> sz) || !parse_double(sx, x) || !parse_double(sy, y) || !parse_double(sz, z))
        fail(name, number, "vertex needs three numbers");
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) fail(name, number, "vertex is not finite");
      mesh.vertices_ned_m.push_back(to_ned(x, y, z));
      ++in_facet;
    } else if (tag == "endloop") {
      if (in_facet != 3) fail(name, number, "facet with " + std::to_string(in_facet) + " vertices, expected 3");
      const auto i = static_cast<std::uint32_t>(mesh.vertices_ned_m.size() - 3);
      mesh.triangles.push_back({i, i + 1, i + 2});
      in_facet = 0;
    }
  }
  check_loaded_mesh(mesh, name);
  return mesh;
}

Heightmap parse_heightmap_csv(const std::string& text, const std::string& name) {
  Heightmap map;
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    if (line[0] == '#') {
      const auto eq = line.find('=');
      if (eq == std::string::npos) continue;
      std::string key = line.substr(1, eq - 1);
      key.erase(0, key.find_first_not_of(" \t"));
      key.erase(key.find_last_not_of(" \t") + 1);
      double v;
      if (!parse_double(line.substr(eq + 1), v) || !std::isfinite(v)) fail(name, number, key + ": not a finite number");
      if (key == "spacing_m") map.spacing_m = v;
      else if (key == "origin_north_m") map.origin_north_m = v;
      else if (key == "origin_east_m") map.origin_east_m = v;
      else fail(name, number, "unknown header key '" + key + "' (spacing_m, origin_north_m, origin_east_m)");
      continue;
    }
    std::stringstream cells(line);
    std::string cell;
    int column = 0;
    while (std::getline(cells, cell, ',')) {
      ++column;
      double v;
      if (!parse_double(cell, v)) fail(name, number, "column " + std::to_string(column) + ": '" + cell + "' is not a number");
      if (!std::isfinite(v)) fail(name, number, "column " + std::to_string(column) + ": height is not finite");
      map.height_up_m.push_back(v);
    }
    if (map.rows == 0) map.columns = column;
    else if (column != map.columns)
      fail(name, number, std::to_string(column) + " columns, the first row has " + std::to_string(map.columns));
    ++map.rows;
  }
  if (const std::string e = check_heightmap(map); !e.empty()) fail(name, 0, e);
  return map;
}

Heightmap parse_pgm(const std::string& bytes, const std::string& name, double spacing_m, double height_range_m) {
  // Header: magic, width, height, maxval, separated by whitespace and '#' comments, then one whitespace.
  std::size_t at = 0;
  auto token = [&]() {
    for (;;) {
      while (at < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[at]))) ++at;
      if (at < bytes.size() && bytes[at] == '#') {
        while (at < bytes.size() && bytes[at] != '\n') ++at;
        continue;
      }
      break;
    }
    const std::size_t start = at;
    while (at < bytes.size() && !std::isspace(static_cast<unsigned char>(bytes[at]))) ++at;
    return bytes.substr(start, at - start);
  };
  const std::string magic = token();
  if (magic != "P2" && magic != "P5") fail(name, 0, "not a PGM image (expected P2 or P5)");
  // Whole tokens of digits only ("20000P2" is not a width).
  auto number = [&]() {
    const std::string t = token();
    if (t.empty() || t.size() > 6 || t.find_first_not_of("0123456789") != std::string::npos) return -1L;
    return std::strtol(t.c_str(), nullptr, 10);
  };
  const long width = number(), height = number();
  const long maxval = number();
  if (width < 2 || height < 2 || width > 20000 || height > 20000) fail(name, 0, "PGM size must be 2..20000 pixels a side");
  if (maxval < 1 || maxval > 65535) fail(name, 0, "PGM maxval must be 1..65535");
  if (!(spacing_m > 0.0) || !std::isfinite(spacing_m)) fail(name, 0, "spacing_m must be positive");
  if (!std::isfinite(height_range_m)) fail(name, 0, "height_m must be finite");
  // Every pixel takes a byte or two (P5) or a digit and a separator (P2): the data must be there before the map is
  // allocated (a 20000 x 20000 header on a short file asked for 3.2 GB; found by fuzz_pgm).
  const std::size_t pixels = static_cast<std::size_t>(width * height), left = bytes.size() - std::min(bytes.size(), at);
  if (magic == "P5" ? left < 1 + pixels * (maxval > 255 ? 2 : 1) : left < 2 * pixels - 1)
    fail(name, 0, "PGM data truncated: " + std::to_string(left) + " bytes for " + std::to_string(pixels) + " pixels");
  Heightmap map;
  map.rows = static_cast<int>(height);
  map.columns = static_cast<int>(width);
  map.spacing_m = spacing_m;
  map.origin_north_m = -0.5 * (height - 1) * spacing_m;
  map.origin_east_m = -0.5 * (width - 1) * spacing_m;
  map.height_up_m.resize(static_cast<std::size_t>(width * height));
  const std::size_t count = map.height_up_m.size();
  if (magic == "P5") {
    ++at;  // the single whitespace after maxval
    const std::size_t bytes_per = maxval > 255 ? 2 : 1;
    if (bytes.size() < at + count * bytes_per)
      fail(name, 0, "PGM data truncated: " + std::to_string(bytes.size() - std::min(bytes.size(), at)) + " bytes for " +
                        std::to_string(count * bytes_per));
    for (std::size_t i = 0; i < count; ++i) {
      const auto* p = reinterpret_cast<const unsigned char*>(bytes.data() + at + i * bytes_per);
      const unsigned v = bytes_per == 2 ? (p[0] << 8 | p[1]) : p[0];  // 16-bit PGM is big-endian
      if (v > static_cast<unsigned>(maxval)) fail(name, 0, "pixel " + std::to_string(i + 1) + " exceeds maxval");
      map.height_up_m[i] = height_range_m * v / maxval;
    }
  } else {
    for (std::size_t i = 0; i < count; ++i) {
      const std::string t = token();
      char* end = nullptr;
      const long v = std::strtol(t.c_str(), &end, 10);
      if (t.empty() || *end != '\0' || v < 0 || v > maxval)
        fail(name, 0, "pixel " + std::to_string(i + 1) + ": '" + t + "' is not in 0..maxval");
      map.height_up_m[i] = height_range_m * v / maxval;
    }
  }
  return map;
}

Backend parse_backend(const std::string& name) {
  if (name == "embree") return Backend::kEmbree;
  if (name == "octomap") return Backend::kOctomap;
  throw TerrainInputError("backend '" + name + "': expected embree or octomap");
}

TerrainSource load_terrain_source(const std::string& spec) {
  TerrainSource src;
  src.spec = spec;
  if (is_builtin_spec(spec)) {
    BuiltinTerrain b;
    if (const std::string e = parse_builtin(spec, b); !e.empty()) throw TerrainInputError(spec + ": " + e);
    src.mesh = builtin_mesh(b);
    return src;
  }
  // PGM heightmaps take their scale after the path: FILE.pgm:spacing_m=S,height_m=H.
  const auto pgm_at = spec.find(".pgm:");
  if (pgm_at != std::string::npos || lower_extension(spec) == "pgm") {
    const std::string path = pgm_at == std::string::npos ? spec : spec.substr(0, pgm_at + 4);
    double spacing_m = 1.0, height_m = 10.0;
    if (pgm_at != std::string::npos) {
      std::stringstream list(spec.substr(pgm_at + 5));
      std::string item;
      while (std::getline(list, item, ',')) {
        const auto eq = item.find('=');
        double v = 0.0;
        const std::string key = item.substr(0, eq);
        if (eq == std::string::npos || !parse_double(item.substr(eq + 1), v) || !std::isfinite(v))
          throw TerrainInputError(spec + ": '" + item + "': expected spacing_m=S or height_m=H with a finite number");
        if (key == "spacing_m") spacing_m = v;
        else if (key == "height_m") height_m = v;
        else throw TerrainInputError(spec + ": unknown PGM key '" + key + "' (spacing_m, height_m)");
      }
    }
    src.mesh = heightmap_to_mesh(parse_pgm(read_whole_file(path), path, spacing_m, height_m));
    return src;
  }
  const std::string ext = lower_extension(spec);
  if (ext == "obj") src.mesh = parse_obj(read_whole_file(spec), spec);
  else if (ext == "stl") src.mesh = parse_stl(read_whole_file(spec), spec);
  else if (ext == "csv") src.mesh = heightmap_to_mesh(parse_heightmap_csv(read_whole_file(spec), spec));
  else if (ext == "bt" || ext == "ot") src.octree = read_octree(spec, ext);
  else throw TerrainInputError(spec + ": unknown terrain (builtin:flat|slope|hills|steps, .obj, .stl, .csv, .pgm, .bt, .ot)");
  return src;
}

std::unique_ptr<Terrain> make_terrain(const TerrainSource& source, Backend backend, double res) {
  try {
    if (source.octree) {
      if (backend == Backend::kEmbree)
        throw TerrainInputError(source.spec + ": an OctoMap occupancy map runs on the octomap backend only");
      return make_octomap_terrain(source.octree);
    }
    if (backend == Backend::kEmbree) return make_embree_terrain(source.mesh);
    return make_octomap_terrain(mesh_to_octree(source.mesh, res));
  } catch (const std::invalid_argument& e) {
    throw TerrainInputError(source.spec + ": " + e.what());
  }
}

std::unique_ptr<Terrain> load_terrain(const std::string& spec, Backend backend, double res) {
  return make_terrain(load_terrain_source(spec), backend, res);
}

}  // namespace helisim::terrain
