# Finds the dependencies of libmeshmark. Natively they come from Debian's
# packages (scripts/setup-deps.sh installs them); under Emscripten from the
# prefix that scripts/build-wasm-deps.sh fills (MESHMARK_WASM_PREFIX).
if(EMSCRIPTEN)
  set(MESHMARK_WASM_PREFIX "" CACHE PATH "Prefix with OpenMesh/Draco built by emcc")
  find_package(Eigen3 3.3 REQUIRED NO_MODULE PATHS /usr/share/eigen3/cmake NO_DEFAULT_PATH)
else()
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
endif()
find_package(OpenMesh REQUIRED)
if(MESHMARK_WITH_GLTF)
  find_package(draco REQUIRED)
endif()
