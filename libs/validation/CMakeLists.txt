# Model validation against flight data: record parsing (from text), the model extensions as configuration keys, the
# output-error and frequency-domain fits of libs/plant's vehicle with Ceres, synthetic records. Pure: no DDS, no file
# I/O.
find_package(Ceres REQUIRED)
find_package(Threads REQUIRED)
add_library(helisim_validation src/record.cpp src/extensions.cpp src/validate.cpp src/synthetic.cpp)
target_include_directories(helisim_validation PUBLIC include)
target_link_libraries(helisim_validation PUBLIC helisim_plant helisim_random PRIVATE helisim_hover_control Ceres::ceres
                      Threads::Threads)
