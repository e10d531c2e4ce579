// The recorder's HDF5 dataset as a flight record, from arbitrary bytes (written to /dev/shm: HDF5 reads files).
#include <fstream>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "record_hdf5.hpp"

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, unsigned long size) {
  static const std::string path = "/dev/shm/helisim_fuzz_" + std::to_string(getpid()) + ".h5";
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), long(size));
  try {
    (void)helisim::cli::read_record_hdf5(path, 0.3);
  } catch (const std::runtime_error&) {
  }
  return 0;
}
