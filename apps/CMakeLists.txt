# The CLI's logic is a library of its own so that the Python package's console
# script runs the same code (meshmark_cli_main).
add_library(meshmark_cli_lib STATIC cli_main.cpp)
target_include_directories(meshmark_cli_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(meshmark_cli_lib PUBLIC meshmark::meshmark)
if(MESHMARK_WITH_GLTF AND EXISTS ${PROJECT_SOURCE_DIR}/libmeshmark/include/meshmark/gltf.hpp)
  target_compile_definitions(meshmark_cli_lib PRIVATE MESHMARK_CLI_WITH_GLTF=1)
endif()
add_executable(meshmark_cli main.cpp)
set_target_properties(meshmark_cli PROPERTIES OUTPUT_NAME meshmark)
target_link_libraries(meshmark_cli PRIVATE meshmark_cli_lib)
install(TARGETS meshmark_cli RUNTIME DESTINATION bin)

# Generated models for the tests and the demo (the repository holds no copied models).
add_executable(meshmark_fixture ${PROJECT_SOURCE_DIR}/tools/make_fixture.cpp)
set_target_properties(meshmark_fixture PROPERTIES OUTPUT_NAME meshmark-fixture)
target_include_directories(meshmark_fixture PRIVATE ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(meshmark_fixture PRIVATE meshmark::meshmark)
