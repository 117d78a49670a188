# The WebAssembly module: libmeshmark (built by libmeshmark/CMakeLists.txt from
# the same sources as the native library) + an embind layer, linked by emcc
# into one ES module, then assembled with the JS wrapper, the TypeScript types
# and package.json into an npm package folder:
#   <build>/bindings/wasm/pkg/{meshmark.js, meshmark_core.js, meshmark_core.wasm,
#                              index.d.ts, package.json, README.md}
# Configure with (scripts/build-wasm-deps.sh prints the prefix):
#   emcmake cmake -S . -B build-wasm -DMESHMARK_BUILD_WASM=ON -DMESHMARK_WASM_PREFIX=<prefix>
if(NOT EMSCRIPTEN)
  message(FATAL_ERROR "bindings/wasm needs the Emscripten toolchain (emcmake cmake ...)")
endif()

set(MESHMARK_WASM_PKG_DIR ${CMAKE_CURRENT_BINARY_DIR}/pkg)

add_executable(meshmark_wasm src/bindings.cpp)
set_target_properties(meshmark_wasm PROPERTIES
  OUTPUT_NAME meshmark_core
  RUNTIME_OUTPUT_DIRECTORY ${MESHMARK_WASM_PKG_DIR})
target_include_directories(meshmark_wasm PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(meshmark_wasm PRIVATE meshmark::meshmark OpenMeshCore)
# glTF/GLB (+ Draco) through meshmark/gltf.hpp, when the library has it.
file(GLOB MESHMARK_WASM_GLTF_SOURCES ${PROJECT_SOURCE_DIR}/libmeshmark/src/gltf*.cpp)
if(MESHMARK_WITH_GLTF AND MESHMARK_WASM_GLTF_SOURCES
   AND EXISTS ${PROJECT_SOURCE_DIR}/libmeshmark/include/meshmark/gltf.hpp)
  target_compile_definitions(meshmark_wasm PRIVATE MESHMARK_WASM_WITH_GLTF=1)
  set(MESHMARK_WASM_GLTF ON)
else()
  set(MESHMARK_WASM_GLTF OFF)
  message(STATUS "meshmark wasm: no glTF sources in libmeshmark; the module reads OBJ/PLY/OFF/STL only")
endif()

# Link settings (see docs/wasm.md):
# - one ES module, created by a factory (MODULARIZE + EXPORT_ES6);
# - ENVIRONMENT=web: the glue has no node code paths (which would need
#   require/__dirname inside an ES module); under node the wrapper hands the
#   module its .wasm bytes (wasmBinary), so the same files serve both;
# - no filesystem: bytes in, bytes out;
# - wasm exception handling, so meshmark::Error is caught in the embind layer
#   without the cost of JS-based exceptions in the hot loops.
target_link_options(meshmark_wasm PRIVATE
  --bind
  -sMODULARIZE=1
  -sEXPORT_ES6=1
  -sEXPORT_NAME=createMeshmarkCore
  -sENVIRONMENT=web
  -sALLOW_MEMORY_GROWTH=1
  -sINITIAL_MEMORY=33554432
  -sMAXIMUM_MEMORY=2147483648
  -sFILESYSTEM=0
  -sDYNAMIC_EXECUTION=0
  -sTEXTDECODER=2
  -sINCOMING_MODULE_JS_API=[wasmBinary,locateFile,print,printErr,instantiateWasm]
)

# The package folder: the emcc output plus the hand-written files.
set(MESHMARK_WASM_STATIC_FILES js/meshmark.js index.d.ts README.md)
foreach(f ${MESHMARK_WASM_STATIC_FILES})
  get_filename_component(n ${f} NAME)
  add_custom_command(TARGET meshmark_wasm POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${f} ${MESHMARK_WASM_PKG_DIR}/${n})
endforeach()
configure_file(package.json.in ${MESHMARK_WASM_PKG_DIR}/package.json @ONLY)
