# meshmark-bench: wall/CPU time of embed, detect and recover and the peak
# resident memory, per corpus model. A benchmark, not a test: nothing here is
# registered with ctest. `make bench` runs build/bin/meshmark-bench.
add_executable(meshmark_bench meshmark_bench.cpp)
set_target_properties(meshmark_bench PROPERTIES OUTPUT_NAME meshmark-bench)
target_link_libraries(meshmark_bench PRIVATE meshmark::meshmark)
# Where to look for ../shared/corpus when neither --corpus nor MESHMARK_CORPUS is given,
# and what the program prints about its own build.
target_compile_definitions(meshmark_bench PRIVATE
  MESHMARK_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MESHMARK_BENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
  MESHMARK_BENCH_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
if(MESHMARK_WITH_GLTF)
  # .glb/.gltf corpus models are read through meshmark::gltf (first usable mesh).
  target_compile_definitions(meshmark_bench PRIVATE MESHMARK_BENCH_WITH_GLTF=1)
endif()
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(meshmark_bench PRIVATE -Wall -Wextra)
endif()

# meshmark-stages: per-stage timings of the analysis (curvature filter, its
# closed-loop variant, patches, patch distances) on one model; uses the
# library's internal stage functions.
add_executable(meshmark_stages stage_bench.cpp)
set_target_properties(meshmark_stages PROPERTIES OUTPUT_NAME meshmark-stages)
target_include_directories(meshmark_stages PRIVATE ${PROJECT_SOURCE_DIR}/libmeshmark/src ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(meshmark_stages PRIVATE meshmark::meshmark Eigen3::Eigen)

# meshmark-fold: the global layer's largest offset slope, the face normals'
# turn and the recovered PSNR per model (docs/method.md §8); uses the
# library's internal global-layer functions.
add_executable(meshmark_fold global_fold.cpp)
set_target_properties(meshmark_fold PROPERTIES OUTPUT_NAME meshmark-fold)
target_include_directories(meshmark_fold PRIVATE ${PROJECT_SOURCE_DIR}/libmeshmark/src ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(meshmark_fold PRIVATE meshmark::meshmark Eigen3::Eigen)
if(MESHMARK_WITH_GLTF)
  target_compile_definitions(meshmark_fold PRIVATE MESHMARK_BENCH_WITH_GLTF=1)
endif()

# meshmark-claims: the cost of a forger's try against a format 6 record and
# what a search of tries reaches (docs/claims.md); uses the library's
# internal derivation.
add_executable(meshmark_claims claims_search.cpp)
set_target_properties(meshmark_claims PROPERTIES OUTPUT_NAME meshmark-claims)
target_include_directories(meshmark_claims PRIVATE ${PROJECT_SOURCE_DIR}/libmeshmark/src ${PROJECT_SOURCE_DIR}/tools)
target_include_directories(meshmark_claims SYSTEM PRIVATE ${MESHMARK_SODIUM_INCLUDE_DIR})
target_link_libraries(meshmark_claims PRIVATE meshmark::meshmark ${MESHMARK_SODIUM_LIBRARY})
