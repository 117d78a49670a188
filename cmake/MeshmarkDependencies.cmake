# Finds the dependencies of libmeshmark. Natively they come from Debian's
# packages (scripts/setup-deps.sh installs them); under Emscripten from the
# prefix that scripts/build-wasm-deps.sh fills (MESHMARK_WASM_PREFIX).
if(EMSCRIPTEN)
  set(MESHMARK_WASM_PREFIX "$ENV{MESHMARK_WASM_PREFIX}" CACHE PATH "Prefix with OpenMesh/Draco built by emcc")
  if(NOT MESHMARK_WASM_PREFIX OR NOT EXISTS "${MESHMARK_WASM_PREFIX}/include/tiny_gltf.h"
     OR NOT EXISTS "${MESHMARK_WASM_PREFIX}/include/nlohmann/json.hpp")
    message(FATAL_ERROR "MESHMARK_WASM_PREFIX='${MESHMARK_WASM_PREFIX}' is not a prefix made by "
      "scripts/build-wasm-deps.sh: run that script and pass -DMESHMARK_WASM_PREFIX=<the path it prints>")
  endif()
  # The prefix holds emcc-built static libraries and their CMake packages; the
  # toolchain only searches its sysroot for packages, so name them directly.
  list(APPEND CMAKE_FIND_ROOT_PATH "${MESHMARK_WASM_PREFIX}")
  list(PREPEND CMAKE_PREFIX_PATH "${MESHMARK_WASM_PREFIX}")
  # (plain checks, not find_path: its cached answer would outlive a new prefix)
  unset(_mm_om_dir)
  unset(_mm_draco_dir)
  unset(_mm_meshopt_dir)
  foreach(d lib/cmake/OpenMesh share/OpenMesh/cmake)
    if(NOT _mm_om_dir AND EXISTS "${MESHMARK_WASM_PREFIX}/${d}/OpenMeshConfig.cmake")
      set(_mm_om_dir "${MESHMARK_WASM_PREFIX}/${d}")
    endif()
  endforeach()
  foreach(d lib/cmake/draco share/cmake/draco)
    if(NOT _mm_draco_dir AND EXISTS "${MESHMARK_WASM_PREFIX}/${d}/draco-config.cmake")
      set(_mm_draco_dir "${MESHMARK_WASM_PREFIX}/${d}")
    endif()
  endforeach()
  foreach(d lib/cmake/meshoptimizer share/cmake/meshoptimizer)
    if(NOT _mm_meshopt_dir AND EXISTS "${MESHMARK_WASM_PREFIX}/${d}/meshoptimizerConfig.cmake")
      set(_mm_meshopt_dir "${MESHMARK_WASM_PREFIX}/${d}")
    endif()
  endforeach()
  if(NOT _mm_om_dir OR NOT _mm_draco_dir OR NOT _mm_meshopt_dir)
    message(FATAL_ERROR "OpenMesh, Draco or meshoptimizer CMake package missing under ${MESHMARK_WASM_PREFIX}: "
      "rerun scripts/build-wasm-deps.sh")
  endif()
  set(OpenMesh_DIR "${_mm_om_dir}" CACHE PATH "" FORCE)
  set(draco_DIR "${_mm_draco_dir}" CACHE PATH "" FORCE)
  set(meshoptimizer_DIR "${_mm_meshopt_dir}" CACHE PATH "" FORCE)
  # Eigen is header-only: the host's package, found explicitly (never -I/usr/include).
  find_package(Eigen3 3.3 REQUIRED NO_MODULE PATHS /usr/share/eigen3/cmake
    NO_DEFAULT_PATH NO_CMAKE_FIND_ROOT_PATH)
  # Header-only tinygltf and nlohmann/json, copied into the prefix by the script.
  include_directories(SYSTEM "${MESHMARK_WASM_PREFIX}/include")
  # OpenMesh is static here: its readers/writers register only with OM_STATIC_BUILD.
  add_compile_definitions(OM_STATIC_BUILD)
  # C++ exceptions (meshmark::Error) are caught at the embind boundary: native
  # wasm exception handling, which costs nothing on the non-throwing path
  # (Emscripten's default JS-based catching wraps every call that may throw).
  add_compile_options(-fwasm-exceptions)
  add_link_options(-fwasm-exceptions)
else()
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  # Pin Debian's Draco: DracoPy's wheel (used by the evaluation) installs a
  # Draco CMake package of its own into the venv, which find_package would
  # otherwise pick up inside `pip install .` (it lacks what gltf.cpp uses).
  if(NOT draco_DIR AND CMAKE_LIBRARY_ARCHITECTURE AND EXISTS "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/draco/draco-config.cmake")
    set(draco_DIR "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/draco" CACHE PATH "Draco CMake package (Debian's)")
  endif()
endif()
find_package(OpenMesh REQUIRED)
if(MESHMARK_WITH_GLTF)
  find_package(draco REQUIRED)
  # EXT_meshopt_compression: Debian's libmeshoptimizer-dev natively, the same
  # source built by emcc for WASM.
  find_package(meshoptimizer REQUIRED)
endif()

# Ed25519 signatures and SHA-512 (libsodium): Debian's libsodium-dev natively,
# the same source built by emcc into the prefix for WASM. Found as a path (not
# an imported target) so that a static libmeshmark's exported link names it
# for consumers as it is.
if(EMSCRIPTEN)
  set(_mm_sodium_hints PATHS "${MESHMARK_WASM_PREFIX}/lib" "${MESHMARK_WASM_PREFIX}/include" NO_DEFAULT_PATH
      NO_CMAKE_FIND_ROOT_PATH)
else()
  set(_mm_sodium_hints)
endif()
find_library(MESHMARK_SODIUM_LIBRARY NAMES sodium ${_mm_sodium_hints})
find_path(MESHMARK_SODIUM_INCLUDE_DIR sodium.h ${_mm_sodium_hints})
if(NOT MESHMARK_SODIUM_LIBRARY OR NOT MESHMARK_SODIUM_INCLUDE_DIR)
  message(FATAL_ERROR "libsodium not found: scripts/setup-deps.sh installs libsodium-dev "
    "(and scripts/build-wasm-deps.sh builds it for WASM)")
endif()
