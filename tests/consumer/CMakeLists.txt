# A downstream project: finds the installed meshmark package and uses both APIs.
cmake_minimum_required(VERSION 3.18)
project(meshmark_consumer LANGUAGES C CXX)
find_package(meshmark 0.1 REQUIRED)
add_executable(consumer_c consumer.c)
target_link_libraries(consumer_c PRIVATE meshmark::meshmark)
add_executable(consumer_cpp consumer.cpp)
target_link_libraries(consumer_cpp PRIVATE meshmark::meshmark)
