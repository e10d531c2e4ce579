# The vehicle as every command flies it: airframe, actuators, wind and ground effect over the terrain, the sensors'
# output equation; one step function (docs/plant.md). Pure: no DDS, no file I/O.
add_library(helisim_plant src/plant.cpp src/linear.cpp)
target_include_directories(helisim_plant PUBLIC include)
target_link_libraries(helisim_plant PUBLIC helisim_analysis helisim_parameter_file helisim_actuators helisim_disturbances
                      helisim_sensors helisim_terrain)
