# Hover and position hold by discrete LQR on the linearized model. Pure: no DDS, no file I/O.
add_library(helisim_hover_control src/hover_controller.cpp)
target_include_directories(helisim_hover_control PUBLIC include)
target_link_libraries(helisim_hover_control PUBLIC helisim_analysis)
