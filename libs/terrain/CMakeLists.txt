# Terrain ray queries (Embree 3, OctoMap), built-in terrains, mesh -> occupancy, ultrasonic ranging. No file I/O.
find_package(embree 3 REQUIRED)
find_package(octomap REQUIRED)
add_library(helisim_terrain src/mesh.cpp src/embree_terrain.cpp src/octomap_terrain.cpp src/ranging.cpp)
target_include_directories(helisim_terrain PUBLIC include)
target_include_directories(helisim_terrain SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(helisim_terrain PUBLIC Eigen3::Eigen ${OCTOMAP_LIBRARIES} PRIVATE embree)
# Ground effect from the terrain under the rotor, and trim in ground effect (needs the flight model and trim).
add_library(helisim_rotor_ground_effect src/rotor_ground_effect.cpp)
target_link_libraries(helisim_rotor_ground_effect PUBLIC helisim_terrain helisim_analysis)
