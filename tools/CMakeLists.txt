add_executable(helisim helisim/main.cpp helisim/run.cpp helisim/fused.cpp helisim/scenario.cpp helisim/terrain_cmd.cpp
                       helisim/validate.cpp helisim/thesis.cpp helisim/record_hdf5.cpp helisim/batch.cpp helisim/simulate.cpp helisim/vehicle_cli.cpp
                       helisim/lab_keys.cpp)
target_link_libraries(helisim PRIVATE helisim_analysis helisim_parameter_file CLI11::CLI11 nlohmann_json::nlohmann_json
                                      tomlplusplus::tomlplusplus helisim_terrain_io helisim_plant helisim_config_io
                                      helisim_service_common helisim_dataset_writer
                                      helisim_validation helisim_flight_log helisim_realtime helisim_flight_test
                                      helisim_nn_control helisim_batch helisim_cores helisim_pilot_input HDF5::HDF5)
target_compile_definitions(helisim PRIVATE HELISIM_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/helisim/plot.py"
                                          HELISIM_THESIS_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/helisim/thesis_report.py"
                                          HELISIM_REFERENCE_DIR="${HELISIM_REFERENCE_DIR}"
                                          HELISIM_BATCH_SUMMARIZE_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/helisim/batch_summarize.py"
                                          HELISIM_PLOT_DATASET_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/helisim/plot_dataset.py"
                                          HELISIM_DEPLOY_DIR="${CMAKE_SOURCE_DIR}/deploy"
                                          HELISIM_IDL_DIR="${CMAKE_SOURCE_DIR}/idl"
                                          HELISIM_VALIDATE_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/helisim/plot_validate.py")
set_target_properties(helisim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${HELISIM_BIN_DIR})

# The platform's stalls, measured beside a real-time run (libs/realtime/stalls.hpp).
add_executable(helisim-stall-probe stall_probe/main.cpp)
target_link_libraries(helisim-stall-probe PRIVATE helisim_realtime CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads)
set_target_properties(helisim-stall-probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${HELISIM_BIN_DIR})

# A user-space impaired link between network namespaces (loss, delay with jitter, a partition), for kernels without
# sch_netem: the fault campaign's link (tests/runtime/fault_campaign_test.py, docs/faults.md).
add_executable(helisim-netem-link netem_link/main.cpp)
target_link_libraries(helisim-netem-link PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(helisim-netem-link PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${HELISIM_BIN_DIR})
