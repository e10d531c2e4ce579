add_library(helisim_actuators src/servo.cpp src/yaw_damper.cpp src/actuators.cpp)
target_include_directories(helisim_actuators PUBLIC include)
target_link_libraries(helisim_actuators PUBLIC helisim_flight_model)
