// Terrain files from arbitrary bytes, one target per format (HELISIM_FUZZ_TERRAIN_*): the parsers on text, and the
// OctoMap loader through a file (it reads files only; /dev/shm, one per process).
#include <fstream>
#include <string>
#include <unistd.h>

#include "helisim/terrain_io/terrain_io.hpp"

namespace ht = helisim::terrain;

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
#if defined(HELISIM_FUZZ_TERRAIN_obj)
    (void)ht::parse_obj(bytes, "fuzz.obj");
#elif defined(HELISIM_FUZZ_TERRAIN_stl)
    (void)ht::parse_stl(bytes, "fuzz.stl");
#elif defined(HELISIM_FUZZ_TERRAIN_pgm)
    (void)ht::parse_pgm(bytes, "fuzz.pgm", 1.0, 10.0);
#elif defined(HELISIM_FUZZ_TERRAIN_heightmap_csv)
    (void)ht::parse_heightmap_csv(bytes, "fuzz.csv");
#elif defined(HELISIM_FUZZ_TERRAIN_octomap)
    // The first line says which: "# Octomap OcTree binary file" (.bt) or "# Octomap OcTree file" (.ot).
    const bool binary = bytes.substr(0, bytes.find('\n')).find("binary") != std::string::npos;
    const std::string path = "/dev/shm/helisim_fuzz_" + std::to_string(getpid()) + (binary ? ".bt" : ".ot");
    std::ofstream(path, std::ios::binary) << bytes;
    (void)ht::load_terrain_source(path);
#endif
  } catch (const ht::TerrainInputError&) {
  }
  return 0;
}
