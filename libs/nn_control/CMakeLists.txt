# Neural-network-augmented model inversion (thesis Ch. 8). Pure: no DDS, no file I/O.
add_library(helisim_nn_control src/nn_controller.cpp src/nn_experiment.cpp src/pch_loop_model.cpp src/waypoints.cpp)
target_include_directories(helisim_nn_control PUBLIC include)
target_link_libraries(helisim_nn_control PUBLIC helisim_analysis helisim_actuators helisim_sensors helisim_plant)
