# A downstream project in C alone (no C++ enabled): the static package must
# bring the C++ runtime its library needs.
cmake_minimum_required(VERSION 3.18)
project(meshmark_c_consumer LANGUAGES C)
find_package(meshmark 0.1 REQUIRED)
add_executable(consumer_c_only ../consumer.c)
target_link_libraries(consumer_c_only PRIVATE meshmark::meshmark)
