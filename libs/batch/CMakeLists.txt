add_library(helisim_batch src/plan.cpp)
target_include_directories(helisim_batch PUBLIC include)
target_link_libraries(helisim_batch PUBLIC helisim_random PRIVATE tomlplusplus::tomlplusplus)
