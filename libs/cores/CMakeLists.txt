# Each role's per-frame logic on the topics' sample types (idl/), with no DDS participant: the services' shells and
# `helisim run --executor fused` call the same functions (docs/runtime.md, "Executors").
add_library(helisim_cores src/cores.cpp)
target_include_directories(helisim_cores PUBLIC include)
target_link_libraries(helisim_cores PUBLIC helisim_msgs helisim_plant helisim_hover_control helisim_nn_control
                      helisim_config_io helisim_terrain_io helisim_realtime nlohmann_json::nlohmann_json)
