# One executable per service, each a thin wrapper: subscribe, call a library in libs/, publish.
add_library(helisim_service_common INTERFACE)
target_include_directories(helisim_service_common INTERFACE common)
target_link_libraries(helisim_service_common INTERFACE helisim_msgs helisim_cores helisim_parameter_file CLI11::CLI11 nlohmann_json::nlohmann_json)

function(helisim_service name)
  add_executable(helisim-${name} ${name}/main.cpp)
  target_link_libraries(helisim-${name} PRIVATE helisim_service_common ${ARGN})
  set_target_properties(helisim-${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${HELISIM_BIN_DIR})
endfunction()

helisim_service(dynamics helisim_realtime helisim_cores)
helisim_service(sensors helisim_cores)
helisim_service(terrain helisim_cores)
helisim_service(controller helisim_cores helisim_pilot_input)

# The recorder's HDF5 layer (file I/O, so it lives with the service, not in libs/).
add_library(helisim_dataset_writer recorder/dataset_writer.cpp)
target_include_directories(helisim_dataset_writer PUBLIC recorder ${HDF5_INCLUDE_DIRS})
target_link_libraries(helisim_dataset_writer PUBLIC ${HDF5_C_LIBRARIES} PRIVATE deflate)
helisim_service(recorder helisim_dataset_writer helisim_config_io)
helisim_service(viewer helisim_flightgear helisim_flight_model helisim_config_io)
# A pilot in the loop: a transmitter or joystick through Linux evdev (libs/pilot_input) on helisim/pilot.
helisim_service(pilot helisim_pilot_input)
