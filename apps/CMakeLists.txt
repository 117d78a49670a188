add_executable(meshmark_cli meshmark_cli.cpp)
set_target_properties(meshmark_cli PROPERTIES OUTPUT_NAME meshmark)
target_link_libraries(meshmark_cli PRIVATE meshmark::meshmark)
install(TARGETS meshmark_cli RUNTIME DESTINATION bin)
