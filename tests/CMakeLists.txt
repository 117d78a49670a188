find_package(GTest REQUIRED)
file(GLOB MESHMARK_CPP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/*.cpp)
if(NOT MESHMARK_WITH_GLTF)
  list(FILTER MESHMARK_CPP_TESTS EXCLUDE REGEX "test_gltf")
endif()
add_executable(meshmark_tests ${MESHMARK_CPP_TESTS})
target_include_directories(meshmark_tests PRIVATE ${PROJECT_SOURCE_DIR}/libmeshmark/src ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(meshmark_tests PRIVATE meshmark::meshmark GTest::gtest GTest::gtest_main Eigen3::Eigen)
target_compile_definitions(meshmark_tests PRIVATE MESHMARK_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MESHMARK_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
if(MESHMARK_WITH_GLTF)
  target_link_libraries(meshmark_tests PRIVATE draco::draco)
endif()
include(GoogleTest)
gtest_discover_tests(meshmark_tests DISCOVERY_TIMEOUT 60
  TEST_FILTER "-GltfCorpus.Sweep")  # the whole-corpus glTF sweep is an evaluation (tests/gltf/corpus-check.sh), not a test
# No ENVIRONMENT property for MESHMARK_CORPUS: a value captured at configure
# time would override the one the tests are run with. The tests read the
# variable at run time and fall back to ../shared/corpus beside the sources.

# The C ABI, compiled as strict C99.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/c/abi_test.c)
add_executable(meshmark_c_abi_test c/abi_test.c)
set_target_properties(meshmark_c_abi_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(meshmark_c_abi_test PRIVATE -std=c99 -pedantic -Werror -Wall -Wextra)
target_link_libraries(meshmark_c_abi_test PRIVATE meshmark::meshmark)
add_test(NAME c_abi COMMAND meshmark_c_abi_test)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/run-cli-tests.sh)
  add_test(NAME cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/run-cli-tests.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/meshmark)
endif()
if(MESHMARK_WITH_GLTF AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/gltf/validate-unit.sh)
  # the Khronos validator (npm gltf-validator, installed by tests/gltf/setup.sh) on our outputs
  add_test(NAME gltf_validator COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/gltf/validate-unit.sh ${CMAKE_BINARY_DIR})
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/consumer/CMakeLists.txt)
  add_test(NAME cmake_consumer COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
endif()
