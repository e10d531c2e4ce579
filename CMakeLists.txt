cmake_minimum_required(VERSION 3.25)
project(helisim VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(HELISIM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HELISIM_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(HELISIM_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; with HELISIM_SANITIZE, tools/fuzz.sh)" OFF)
if(HELISIM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "HELISIM_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  # Coverage instrumentation everywhere; the fuzz targets link libFuzzer's main (tests/fuzz).
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(HELISIM_SANITIZE)
  # -O1 and line tables only, as the sanitizer docs advise for ASan: the sanitizer build of the whole tree takes
  # 8.8 min instead of 17.2 min (-O2 -g) on 2 cores, its tests 137 s instead of 150 s, and reports keep file:line.
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O1 -g1 -DNDEBUG")
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
add_compile_options(-Wall -Wextra -Wpedantic -Wshadow)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(GTest REQUIRED)
find_package(CycloneDDS REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(Threads REQUIRED)

# The helisim command and the service executables sit side by side: `helisim run` starts its siblings.
set(HELISIM_BIN_DIR ${CMAKE_BINARY_DIR}/bin)

enable_testing()
set(HELISIM_REFERENCE_DIR "${CMAKE_SOURCE_DIR}/tests/reference")

add_subdirectory(idl)
add_subdirectory(libs)
add_subdirectory(services)
add_subdirectory(examples)
add_subdirectory(tools)
add_subdirectory(tests)
if(HELISIM_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
