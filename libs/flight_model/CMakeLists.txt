add_library(helisim_flight_model src/parameters.cpp src/model.cpp src/ground_effect.cpp)
target_include_directories(helisim_flight_model PUBLIC include)
target_link_libraries(helisim_flight_model PUBLIC Eigen3::Eigen)
