# The thesis's Chapter 7 flight-test procedures flown on the plant (sine dwells, steps, their fits). Pure.
add_library(helisim_flight_test src/flight_test.cpp)
target_include_directories(helisim_flight_test PUBLIC include)
target_link_libraries(helisim_flight_test PUBLIC helisim_plant helisim_analysis)
