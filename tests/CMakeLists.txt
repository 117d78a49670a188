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
  target_link_libraries(meshmark_tests PRIVATE draco::draco meshoptimizer::meshoptimizer)
  target_compile_definitions(meshmark_tests PRIVATE MESHMARK_WITH_GLTF=1)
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

# The C ABI from four threads at once (results identical to a run alone), and
# the same under ThreadSanitizer: a static build of only the library's core
# sources (no glTF, which the C ABI test does not reach) and that test.
find_package(Threads REQUIRED)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/c/abi_threads.c)
  add_executable(meshmark_c_abi_threads c/abi_threads.c)
  set_target_properties(meshmark_c_abi_threads PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_compile_options(meshmark_c_abi_threads PRIVATE -std=c99 -pedantic -Werror -Wall -Wextra)
  target_compile_definitions(meshmark_c_abi_threads PRIVATE _POSIX_C_SOURCE=200809L)
  target_link_libraries(meshmark_c_abi_threads PRIVATE meshmark::meshmark Threads::Threads)
  add_test(NAME c_abi_threads COMMAND meshmark_c_abi_threads)
endif()
option(MESHMARK_TSAN_TEST "Run the C ABI thread test under ThreadSanitizer" ON)
if(MESHMARK_TSAN_TEST AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/c/abi_threads.c AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  get_target_property(MESHMARK_TSAN_SOURCES meshmark SOURCES)
  list(FILTER MESHMARK_TSAN_SOURCES EXCLUDE REGEX "/gltf[^/]*\\.cpp$")
  add_library(meshmark_tsan STATIC ${MESHMARK_TSAN_SOURCES})
  target_include_directories(meshmark_tsan
    PUBLIC ${PROJECT_SOURCE_DIR}/libmeshmark/include ${PROJECT_BINARY_DIR}/libmeshmark/include
    PRIVATE ${PROJECT_SOURCE_DIR}/libmeshmark/src)
  target_compile_definitions(meshmark_tsan PUBLIC MESHMARK_STATIC
    PRIVATE MESHMARK_BUILDING _USE_MATH_DEFINES EIGEN_DONT_VECTORIZE EIGEN_MPL2_ONLY)
  target_compile_options(meshmark_tsan PRIVATE -fsanitize=thread -O2 -g)
  target_include_directories(meshmark_tsan SYSTEM PRIVATE ${MESHMARK_SODIUM_INCLUDE_DIR})
  target_link_libraries(meshmark_tsan PRIVATE Eigen3::Eigen OpenMeshCore ${MESHMARK_SODIUM_LIBRARY})
  add_executable(meshmark_c_abi_tsan c/abi_threads.c)
  set_target_properties(meshmark_c_abi_tsan PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
    LINKER_LANGUAGE CXX)
  target_compile_definitions(meshmark_c_abi_tsan PRIVATE _POSIX_C_SOURCE=200809L)
  target_compile_options(meshmark_c_abi_tsan PRIVATE -fsanitize=thread -O2 -g)
  target_link_options(meshmark_c_abi_tsan PRIVATE -fsanitize=thread)
  target_link_libraries(meshmark_c_abi_tsan PRIVATE meshmark_tsan Threads::Threads)
  add_test(NAME c_abi_tsan COMMAND meshmark_c_abi_tsan)
  # any report fails the test
  set_tests_properties(c_abi_tsan PROPERTIES ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1:exitcode=66:report_signal_unsafe=0")
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/run-cli-tests.sh)
  add_test(NAME cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/run-cli-tests.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/meshmark)
endif()
add_test(NAME cli_claims COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/run-claims-tests.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/meshmark)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cli/run-write-tests.sh)
  add_test(NAME cli_writes COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/run-write-tests.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/meshmark)
endif()
# Every hostile-input case (../shared/hostile or $MESHMARK_HOSTILE) through the CLI.
if(MESHMARK_WITH_GLTF)
  add_test(NAME hostile_inputs COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/hostile/run_hostile.py
           ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/meshmark)
endif()
if(MESHMARK_WITH_GLTF AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/gltf/validate-unit.sh)
  # the Khronos validator (npm gltf-validator, installed by tests/gltf/setup.sh) on our outputs
  add_test(NAME gltf_validator COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/gltf/validate-unit.sh ${CMAKE_BINARY_DIR})
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/consumer/CMakeLists.txt)
  add_test(NAME cmake_consumer COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
  # the library built shared, and a C++ consumer of it (a build of its own: minutes)
  add_test(NAME cmake_consumer_shared COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run-shared.sh ${PROJECT_SOURCE_DIR})
  set_tests_properties(cmake_consumer_shared PROPERTIES TIMEOUT 1200)
endif()
