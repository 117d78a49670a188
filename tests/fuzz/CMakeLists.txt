# The readers under AddressSanitizer and UBSan, one target per format, built
# on their own (only the reader sources, not the whole library):
#   MESHMARK_FUZZ_ENGINE=libfuzzer  clang's libFuzzer (make fuzz)
#   MESHMARK_FUZZ_ENGINE=driver     a main that runs each file once (make test)
# Configured by tests/fuzz/build.sh.
cmake_minimum_required(VERSION 3.16)
project(meshmark_fuzz VERSION 0.1.0 LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(MESHMARK_FUZZ_ENGINE driver CACHE STRING "libfuzzer or driver")

get_filename_component(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
if(NOT draco_DIR AND CMAKE_LIBRARY_ARCHITECTURE AND EXISTS "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/draco/draco-config.cmake")
  set(draco_DIR "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/draco")
endif()
find_package(OpenMesh REQUIRED)
find_package(draco REQUIRED)
find_package(meshoptimizer REQUIRED)

set(PROJECT_VERSION_MAJOR 0)
configure_file(${ROOT}/cmake/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/meshmark/version.h @ONLY)

set(sanitize -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_compile_options(-O1 -g -ffp-contract=off ${sanitize})
if(MESHMARK_FUZZ_ENGINE STREQUAL "libfuzzer")
  add_compile_options(-fsanitize=fuzzer-no-link)  # coverage of the readers, not only of the targets
endif()
add_link_options(${sanitize})

# What the readers need and nothing else.
add_library(meshmark_readers STATIC
  ${ROOT}/libmeshmark/src/io.cpp ${ROOT}/libmeshmark/src/mesh_checks.cpp ${ROOT}/libmeshmark/src/ply_strips.cpp
  ${ROOT}/libmeshmark/src/limits.cpp ${ROOT}/libmeshmark/src/gltf.cpp ${ROOT}/libmeshmark/src/record.cpp
  ${ROOT}/libmeshmark/src/util.cpp ${ROOT}/libmeshmark/src/gltf_resource.cpp ${ROOT}/libmeshmark/src/output.cpp
  ${ROOT}/libmeshmark/src/gltf_meshopt.cpp ${ROOT}/libmeshmark/src/gltf_scene.cpp ${ROOT}/libmeshmark/src/weld.cpp
  ${ROOT}/libmeshmark/src/signing.cpp ${ROOT}/libmeshmark/src/commitment.cpp)
target_include_directories(meshmark_readers PUBLIC ${ROOT}/libmeshmark/include ${CMAKE_CURRENT_BINARY_DIR}/include
  PRIVATE ${ROOT}/libmeshmark/src)
target_compile_definitions(meshmark_readers PUBLIC MESHMARK_STATIC PRIVATE MESHMARK_BUILDING MESHMARK_WITH_GLTF=1)
find_library(SODIUM_LIBRARY sodium REQUIRED)
target_link_libraries(meshmark_readers PUBLIC OpenMeshCore draco::draco meshoptimizer::meshoptimizer ${SODIUM_LIBRARY})

foreach(target obj ply off stl gltf draco record)
  if(MESHMARK_FUZZ_ENGINE STREQUAL "libfuzzer")
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${target} fuzz_${target}.cpp run_inputs.cpp)
  endif()
  target_link_libraries(fuzz_${target} PRIVATE meshmark_readers)
endforeach()
