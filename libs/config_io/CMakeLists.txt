# The one loader of vehicle configurations (parameter files, presets, a scenario's [wind], overrides): file I/O over
# the pure parsers of libs/parameter_file.
add_library(helisim_config_io src/config_io.cpp)
target_include_directories(helisim_config_io PUBLIC include)
target_link_libraries(helisim_config_io PUBLIC helisim_parameter_file)
