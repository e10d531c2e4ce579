// Terrain files and specs: each format loads to the geometry it describes; bad input is a TerrainInputError naming
// the file, the line or key, and the reason.
#include <gtest/gtest.h>

#include <octomap/OcTree.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "helisim/terrain_io/terrain_io.hpp"

namespace helisim::terrain {
namespace {

namespace fs = std::filesystem;

class TerrainIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("helisim_terrain_io_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& bytes) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p.string();
  }
  std::string error_of(const std::string& spec) {
    try {
      const bool occupancy = spec.size() > 3 && (spec.substr(spec.size() - 3) == ".bt" || spec.substr(spec.size() - 3) == ".ot");
      load_terrain(spec, occupancy ? Backend::kOctomap : Backend::kEmbree);
    } catch (const TerrainInputError& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

// A 10 m square 2 m up (file axes z up), two triangles.
const char* kSquareObj =
    "# square\nv -5 -5 2\nv 5 -5 2\nv 5 5 2\nv -5 5 2\nf 1 2 3\nf 1/1 3/3 4/4\n";

TEST_F(TerrainIo, MeshesAndHeightmapsLoadToTheirGeometry) {
  const std::string obj = write("square.obj", kSquareObj);
  std::string stl = "solid s\n";
  for (const char* facet : {"-5 -5 2|5 -5 2|5 5 2", "-5 -5 2|5 5 2|-5 5 2"}) {
    std::string f = facet;
    stl += "facet normal 0 0 1\nouter loop\n";
    for (std::size_t a = 0, b; a != std::string::npos; a = b == std::string::npos ? b : b + 1) {
      b = f.find('|', a);
      stl += "vertex " + f.substr(a, b == std::string::npos ? std::string::npos : b - a) + "\n";
    }
    stl += "endloop\nendfacet\n";
  }
  stl += "endsolid s\n";
  const std::string stl_path = write("square.stl", stl);
  const std::string csv = write("heights.csv", "# spacing_m = 5\n# origin_north_m = -5\n# origin_east_m = -5\n2,2,2\n2,2,2\n2,2,2\n");
  for (const std::string& spec : {obj, stl_path, csv}) {
    for (Backend b : {Backend::kEmbree, Backend::kOctomap}) {
      const auto t = load_terrain(spec, b, 0.1);
      const HeightReading h = height_above_terrain(*t, {1.0, -2.0, -5.0}, 50.0);  // 5 m up over ground 2 m up
      ASSERT_TRUE(h.valid) << spec;
      EXPECT_NEAR(h.height_m, 3.0, b == Backend::kEmbree ? 1e-5 : 0.1) << spec;  // exact / voxel resolution
    }
  }
}

TEST_F(TerrainIo, PgmHeightmaps) {
  // 3 x 3 pixels, maxval 200, all 100: half of height_m = 4 m -> 2 m up, spacing 5 m (a 10 m square as above).
  std::string p5 = "P5\n# comment\n3 3\n200\n" + std::string(9, static_cast<char>(100));
  const std::string p2 = write("map2.pgm", "P2\n3 3\n200\n100 100 100\n100 100 100\n100 100 100\n");
  for (const std::string& spec : {write("map5.pgm", p5) + ":spacing_m=5,height_m=4", p2 + ":spacing_m=5,height_m=4"}) {
    const auto t = load_terrain(spec, Backend::kEmbree);
    const HeightReading h = height_above_terrain(*t, {1.0, -2.0, -5.0}, 50.0);
    ASSERT_TRUE(h.valid) << spec;
    EXPECT_NEAR(h.height_m, 3.0, 1e-5) << spec;  // float32 coordinates
  }
  EXPECT_NE(error_of(write("short.pgm", "P5\n3 3\n255\nab")).find("truncated"), std::string::npos);
  EXPECT_NE(error_of(write("big.pgm", "P2\n2 2\n10\n1 2 3 11\n")).find("pixel 4"), std::string::npos);
  EXPECT_NE(error_of(p2 + ":scale=3").find("unknown PGM key"), std::string::npos);
  EXPECT_NE(error_of(write("p6.pgm", "P6\n2 2\n255\n")).find("not a PGM"), std::string::npos);
  // fuzz_pgm's timeout: a width of "20000P2" read as 20000, then 20000 x 3200 pixels allocated for a 49-byte file.
  const std::string fuzz_timeout("P5\n#@\r2 3\n20000P2\n3200 100\n1 201\n 100\n1\x82\x82" "0\n1\x82\x82\x82\x82\x82", 49);
  EXPECT_NE(error_of(write("fuzz_timeout.pgm", fuzz_timeout)).find("PGM size"), std::string::npos);
  for (const char* header : {"P5\n20000 20000\n255\n", "P2\n20000 20000\n65535\n1 2 3\n"})
    EXPECT_NE(error_of(write("huge.pgm", header)).find("truncated"), std::string::npos) << header;
}

TEST_F(TerrainIo, OctomapFilesRoundTrip) {
  BuiltinTerrain b;
  ASSERT_EQ(parse_builtin("builtin:flat:height_m=1,extent_m=4", b), "");
  const auto tree = mesh_to_octree(builtin_mesh(b), 0.1);
  const std::string bt = (dir_ / "flat.bt").string(), ot = (dir_ / "flat.ot").string();
  ASSERT_TRUE(tree->writeBinary(bt));
  ASSERT_TRUE(tree->write(ot));
  for (const std::string& spec : {bt, ot}) {
    const auto t = load_terrain(spec, Backend::kOctomap);
    const HeightReading h = height_above_terrain(*t, {0.3, 0.2, -4.0}, 50.0);
    ASSERT_TRUE(h.valid) << spec;
    EXPECT_NEAR(h.height_m, 3.0, 1e-4) << spec;  // 1 m is on the 0.1 m voxel grid: exact up to float32
  }
  try {
    load_terrain(bt, Backend::kEmbree);
    ADD_FAILURE() << "Embree of an OctoMap file must fail";
  } catch (const TerrainInputError& e) {
    EXPECT_NE(std::string(e.what()).find("octomap backend only"), std::string::npos);  // Embree needs a mesh
  }
}

TEST_F(TerrainIo, BadInputIsNamed) {
  // Corrupt .bt: a valid header, then truncated node data.
  BuiltinTerrain b;
  parse_builtin("builtin:flat:extent_m=2", b);
  const std::string good = (dir_ / "good.bt").string();
  ASSERT_TRUE(mesh_to_octree(builtin_mesh(b), 0.1)->writeBinary(good));
  std::ifstream in(good, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string truncated = write("truncated.bt", bytes.substr(0, bytes.size() / 2));
  std::string e = error_of(truncated);
  EXPECT_NE(e.find("truncated.bt"), std::string::npos) << e;
  EXPECT_NE(e.find("corrupt"), std::string::npos) << e;
  // Flipped bytes in the node data of .bt and .ot: loads or fails with the file named, never crashes (seeded; OctoMap's
  // own readers recurse without bound on such data, so the loader walks the node stream first).
  const std::string good_ot = (dir_ / "good.ot").string();
  ASSERT_TRUE(mesh_to_octree(builtin_mesh(b), 0.1)->write(good_ot));
  std::ifstream in_ot(good_ot, std::ios::binary);
  const std::string bytes_ot((std::istreambuf_iterator<char>(in_ot)), std::istreambuf_iterator<char>());
  std::mt19937 rng(17);
  int rejected = 0;
  for (const auto& [original, ext] : {std::pair<std::string, std::string>{bytes, "bt"}, {bytes_ot, "ot"}}) {
    const std::size_t data_at = original.find("\ndata\n") + 6;
    for (int k = 0; k < 100; ++k) {
      std::string bad = original;
      for (int f = 0; f < 3; ++f) bad[data_at + rng() % (bad.size() - data_at)] ^= static_cast<char>(1 + rng() % 255);
      if (k % 10 == 0) bad.resize(data_at + rng() % (bad.size() - data_at));  // truncated as well
      e = error_of(write("flipped." + ext, bad));
      if (!e.empty()) {
        ++rejected;
        EXPECT_NE(e.find("flipped." + ext), std::string::npos) << e;
      }
    }
  }
  EXPECT_GT(rejected, 50);  // most corruptions are caught (a flipped occupancy bit can leave a valid tree)
  for (auto [name, bytes_, reason] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"garbage.bt", "hello world\n", "not an OctoMap"},
           {"garbage.ot", "# Octomap OcTree file\nid OcTree\nsize 99\nres 0.1\ndata\n", "corrupt"},
           {"empty.obj", "# nothing\n", "no triangles"},
           {"badface.obj", "v 0 0 0\nv 1 0 0\nf 1 2 7\n", ":3: face index 7 out of range"},
           {"nanvertex.obj", "v 0 nan 0\n", ":1: vertex is not finite"},
           {"flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "degenerate"},
           {"nan.csv", "1,2,3\n1,nan,3\n", ":2: column 2: height is not finite"},
           {"ragged.csv", "1,2,3\n1,2\n", ":2: 2 columns"},
           {"text.csv", "1,x,3\n1,2,3\n", ":1: column 2: 'x' is not a number"},
           {"one.csv", "1,2,3\n", "at least 2 x 2"},
           {"empty.stl", "", "neither ASCII STL"},
           {"terrain.xyz", "1 2 3\n", "unknown terrain"}}) {
    e = error_of(write(name, bytes_));
    EXPECT_NE(e.find(name), std::string::npos) << e;
    EXPECT_NE(e.find(reason), std::string::npos) << name << ": " << e;
  }
  EXPECT_NE(error_of((dir_ / "missing.obj").string()).find("cannot be read"), std::string::npos);
  EXPECT_NE(error_of("builtin:hills:amplitude_m=nan").find("amplitude_m"), std::string::npos);
  EXPECT_THROW(parse_backend("optix"), TerrainInputError);
}

}  // namespace
}  // namespace helisim::terrain
