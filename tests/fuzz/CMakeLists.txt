# libFuzzer targets (issue 16), built with clang under ASan + UBSan: tools/fuzz.sh TARGET MINUTES configures
# build-fuzz with -DHELISIM_FUZZ=ON and runs one on its seed corpus (tests/fuzz/corpus/TARGET). The crashes they found
# are regression tests of the ordinary suite (each parser's test file).
function(helisim_fuzz name source)
  add_executable(fuzz_${name} ${source})
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
endfunction()

helisim_fuzz(params_toml params_toml.cpp helisim_parameter_file)
helisim_fuzz(record_csv record_csv.cpp helisim_validation)
helisim_fuzz(ulog ulog.cpp helisim_flight_log)
helisim_fuzz(obj terrain.cpp helisim_terrain_io)
helisim_fuzz(stl terrain.cpp helisim_terrain_io)
helisim_fuzz(pgm terrain.cpp helisim_terrain_io)
helisim_fuzz(heightmap_csv terrain.cpp helisim_terrain_io)
helisim_fuzz(octomap terrain.cpp helisim_terrain_io)
foreach(kind obj stl pgm heightmap_csv octomap)
  target_compile_definitions(fuzz_${kind} PRIVATE HELISIM_FUZZ_TERRAIN_${kind})
endforeach()
set(cli ${CMAKE_SOURCE_DIR}/tools/helisim)
helisim_fuzz(scenario_toml scenario_toml.cpp helisim_analysis helisim_parameter_file tomlplusplus::tomlplusplus
             nlohmann_json::nlohmann_json)
target_sources(fuzz_scenario_toml PRIVATE ${cli}/scenario.cpp)
target_include_directories(fuzz_scenario_toml PRIVATE ${cli})
helisim_fuzz(record_hdf5 record_hdf5.cpp helisim_validation HDF5::HDF5)
target_sources(fuzz_record_hdf5 PRIVATE ${cli}/record_hdf5.cpp)
target_include_directories(fuzz_record_hdf5 PRIVATE ${cli})
helisim_fuzz(batch_plan batch_plan.cpp helisim_batch helisim_analysis helisim_parameter_file tomlplusplus::tomlplusplus
             nlohmann_json::nlohmann_json)
target_sources(fuzz_batch_plan PRIVATE ${cli}/scenario.cpp)
target_include_directories(fuzz_batch_plan PRIVATE ${cli})
