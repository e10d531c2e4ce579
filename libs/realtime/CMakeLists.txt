add_library(helisim_realtime src/stalls.cpp)
target_include_directories(helisim_realtime PUBLIC include)
