# The Python extension module meshmark._core: pybind11 over the C++ API.
# Added by the top-level CMakeLists.txt when MESHMARK_BUILD_PYTHON is ON;
# pyproject.toml (scikit-build-core) drives it for `pip install .`.
find_package(Python 3.8 REQUIRED COMPONENTS Interpreter Development.Module)

# Prefer the pybind11 of the Python doing the build (PyPI's, in the build
# environment) over a system copy.
execute_process(COMMAND "${Python_EXECUTABLE}" -m pybind11 --cmakedir
                OUTPUT_VARIABLE _meshmark_pybind11_dir
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
find_package(pybind11 CONFIG REQUIRED HINTS "${_meshmark_pybind11_dir}")

pybind11_add_module(_core MODULE src/module.cpp)
target_link_libraries(_core PRIVATE meshmark::meshmark)
target_compile_definitions(_core PRIVATE MESHMARK_PY_VERSION="${PROJECT_VERSION}")

# The command-line program's logic, when the apps/ build provides it as a
# library: the console script `meshmark` then runs the very same code.
if(TARGET meshmark_cli_lib)
  target_link_libraries(_core PRIVATE meshmark_cli_lib)
  target_include_directories(_core PRIVATE ${PROJECT_SOURCE_DIR}/apps)
  target_compile_definitions(_core PRIVATE MESHMARK_PY_HAVE_CLI=1)
endif()
# glTF helpers, once libmeshmark ships them.
if(MESHMARK_WITH_GLTF AND EXISTS ${PROJECT_SOURCE_DIR}/libmeshmark/include/meshmark/gltf.hpp)
  target_sources(_core PRIVATE src/gltf_bindings.cpp)
  target_compile_definitions(_core PRIVATE MESHMARK_PY_HAVE_GLTF=1)
endif()

if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(_core PRIVATE -Wall -Wextra)
endif()

install(TARGETS _core LIBRARY DESTINATION meshmark COMPONENT python)
