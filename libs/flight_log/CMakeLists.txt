# Autopilot flight logs: the PX4 ULog parser (bytes -> messages) and the mapping of its topics onto a flight record
# for libs/validation. Pure: no file I/O (the caller reads the file).
add_library(helisim_flight_log src/ulog.cpp src/ulog_record.cpp)
target_include_directories(helisim_flight_log PUBLIC include)
target_link_libraries(helisim_flight_log PUBLIC helisim_validation PRIVATE tomlplusplus::tomlplusplus)
