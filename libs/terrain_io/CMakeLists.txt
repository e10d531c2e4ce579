# Terrain files and spec strings: the file I/O for libs/terrain (kept apart so the algorithm library reads no files).
add_library(helisim_terrain_io src/terrain_io.cpp)
target_include_directories(helisim_terrain_io PUBLIC include)
target_include_directories(helisim_terrain_io SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(helisim_terrain_io PUBLIC helisim_terrain)
