add_library(helisim_sensors src/frames.cpp src/bessel.cpp src/sensor.cpp src/ahrs.cpp src/ahrs_ekf.cpp)
target_include_directories(helisim_sensors PUBLIC include)
target_link_libraries(helisim_sensors PUBLIC Eigen3::Eigen helisim_random helisim_flight_model)
