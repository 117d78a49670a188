# libsodium for the WebAssembly module, from the Debian source package the
# native build's libsodium-dev was built from (scripts/build-wasm-deps.sh).
# Debian's source carries no generated configure script, and running one
# under emcc would be slow: this compiles every C file of the library with
# the settings configure would choose for a 32-bit target without assembly,
# threads or CPU-specific code paths.
cmake_minimum_required(VERSION 3.16)
project(sodium_wasm C)

if(NOT SODIUM_SOURCE_DIR)
  message(FATAL_ERROR "pass -DSODIUM_SOURCE_DIR=<the unpacked libsodium source>")
endif()
set(src ${SODIUM_SOURCE_DIR}/src/libsodium)
file(STRINGS ${SODIUM_SOURCE_DIR}/configure.ac ac_init REGEX "^AC_INIT")
string(REGEX MATCH "\\[([0-9.]+)\\]" _ "${ac_init}")
set(VERSION ${CMAKE_MATCH_1})
file(STRINGS ${SODIUM_SOURCE_DIR}/configure.ac lib_major REGEX "^SODIUM_LIBRARY_VERSION_MAJOR=")
file(STRINGS ${SODIUM_SOURCE_DIR}/configure.ac lib_minor REGEX "^SODIUM_LIBRARY_VERSION_MINOR=")
string(REGEX REPLACE ".*=" "" SODIUM_LIBRARY_VERSION_MAJOR "${lib_major}")
string(REGEX REPLACE ".*=" "" SODIUM_LIBRARY_VERSION_MINOR "${lib_minor}")
set(SODIUM_LIBRARY_MINIMAL_DEF "")
set(gen ${CMAKE_CURRENT_BINARY_DIR}/include)
configure_file(${src}/include/sodium/version.h.in ${gen}/sodium/version.h @ONLY)

file(GLOB_RECURSE sources ${src}/*.c)
add_library(sodium STATIC ${sources})
target_include_directories(sodium PRIVATE ${gen}/sodium ${src}/include/sodium ${src}/include/sodium/private)
target_compile_definitions(sodium PRIVATE CONFIGURED=1 NATIVE_LITTLE_ENDIAN=1 HAVE_STDINT_H=1 HAVE_INTTYPES_H=1
                                          HAVE_SYS_MMAN_H=1 HAVE_GETPID=1 SODIUM_STATIC=1)
target_compile_options(sodium PRIVATE -O2 -fno-strict-aliasing -fwrapv)

install(TARGETS sodium ARCHIVE DESTINATION lib)
install(FILES ${src}/include/sodium.h DESTINATION include)
file(GLOB headers ${src}/include/sodium/*.h)
install(FILES ${headers} ${gen}/sodium/version.h DESTINATION include/sodium)
