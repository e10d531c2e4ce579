add_library(helisim_parameter_file src/parameter_file.cpp src/sections.cpp src/vehicle.cpp)
target_include_directories(helisim_parameter_file PUBLIC include)
target_link_libraries(helisim_parameter_file PUBLIC helisim_flight_model helisim_sensors helisim_actuators helisim_disturbances
                      helisim_powertrain
                      PRIVATE tomlplusplus::tomlplusplus)
