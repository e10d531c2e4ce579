# Terrain ray queries (Embree 3, OctoMap), built-in terrains, mesh -> occupancy, ultrasonic ranging. No file I/O.
find_package(embree 3 REQUIRED)
find_package(octomap REQUIRED)
add_library(helisim_terrain src/mesh.cpp src/embree_terrain.cpp src/octomap_terrain.cpp src/ranging.cpp)
target_include_directories(helisim_terrain PUBLIC include)
target_include_directories(helisim_terrain SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(helisim_terrain PUBLIC Eigen3::Eigen helisim_flight_model helisim_random ${OCTOMAP_LIBRARIES} PRIVATE embree)
