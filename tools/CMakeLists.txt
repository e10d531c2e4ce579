add_executable(helisim helisim/main.cpp)
target_link_libraries(helisim PRIVATE helisim_analysis helisim_parameter_file CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(helisim PRIVATE HELISIM_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/helisim/plot.py")
