configure_file(${PROJECT_SOURCE_DIR}/cmake/version.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/include/meshmark/version.h @ONLY)

# Core stages (pure functions) + file I/O. glTF/Draco sources are the gltf*.cpp files.
file(GLOB MESHMARK_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
file(GLOB MESHMARK_GLTF_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/gltf*.cpp)
list(REMOVE_ITEM MESHMARK_CORE_SOURCES ${MESHMARK_GLTF_SOURCES})
if(MESHMARK_WITH_GLTF)
  list(APPEND MESHMARK_CORE_SOURCES ${MESHMARK_GLTF_SOURCES})
endif()

add_library(meshmark ${MESHMARK_CORE_SOURCES})
add_library(meshmark::meshmark ALIAS meshmark)
target_compile_features(meshmark PUBLIC cxx_std_17)
target_include_directories(meshmark
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
    $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(meshmark PRIVATE MESHMARK_BUILDING _USE_MATH_DEFINES EIGEN_DONT_VECTORIZE EIGEN_MPL2_ONLY
  $<$<BOOL:${MESHMARK_WITH_GLTF}>:MESHMARK_WITH_GLTF=1>)
if(NOT BUILD_SHARED_LIBS)
  target_compile_definitions(meshmark PUBLIC MESHMARK_STATIC)
  # A static libmeshmark needs the C++ runtime wherever it is linked. A C
  # program is linked by the C compiler, which does not bring it: the
  # package names it for C links (the C++ compiler's own libraries less the
  # C compiler's, e.g. stdc++ and m).
  set(MESHMARK_CXX_RUNTIME ${CMAKE_CXX_IMPLICIT_LINK_LIBRARIES})
  if(CMAKE_C_IMPLICIT_LINK_LIBRARIES)
    list(REMOVE_ITEM MESHMARK_CXX_RUNTIME ${CMAKE_C_IMPLICIT_LINK_LIBRARIES})
  endif()
  list(REMOVE_DUPLICATES MESHMARK_CXX_RUNTIME)
  foreach(lib ${MESHMARK_CXX_RUNTIME})
    target_link_libraries(meshmark INTERFACE "$<$<LINK_LANGUAGE:C>:${lib}>")
  endforeach()
endif()
target_link_libraries(meshmark PRIVATE Eigen3::Eigen OpenMeshCore ${MESHMARK_SODIUM_LIBRARY})
target_include_directories(meshmark SYSTEM PRIVATE ${MESHMARK_SODIUM_INCLUDE_DIR})
if(MESHMARK_WITH_GLTF)
  target_link_libraries(meshmark PRIVATE draco::draco meshoptimizer::meshoptimizer)
  target_compile_definitions(meshmark PRIVATE TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
endif()
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(meshmark PRIVATE -Wall -Wextra)
endif()
set_target_properties(meshmark PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})

if(NOT EMSCRIPTEN)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  install(TARGETS meshmark EXPORT meshmarkTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/meshmark DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/meshmark/version.h
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/meshmark)
  install(EXPORT meshmarkTargets NAMESPACE meshmark::
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/meshmark)
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/meshmarkConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/meshmarkConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/meshmark)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/meshmarkConfigVersion.cmake
    COMPATIBILITY SameMajorVersion)
  # pkg-config: the library's own link, and for a static library what
  # linking it statically needs (pkg-config --static) in Libs.private.
  set(MESHMARK_PC_CFLAGS "")
  set(MESHMARK_PC_LIBS_PRIVATE "")
  if(NOT BUILD_SHARED_LIBS)
    set(MESHMARK_PC_CFLAGS " -DMESHMARK_STATIC")
    set(_mm_private OpenMeshCore)
    if(MESHMARK_WITH_GLTF)
      list(APPEND _mm_private draco::draco meshoptimizer::meshoptimizer)
    endif()
    foreach(t ${_mm_private})
      string(APPEND MESHMARK_PC_LIBS_PRIVATE " $<TARGET_LINKER_FILE:${t}>")
    endforeach()
    string(APPEND MESHMARK_PC_LIBS_PRIVATE " ${MESHMARK_SODIUM_LIBRARY}")
    foreach(lib ${MESHMARK_CXX_RUNTIME})
      string(APPEND MESHMARK_PC_LIBS_PRIVATE " -l${lib}")
    endforeach()
  endif()
  file(RELATIVE_PATH MESHMARK_PC_TO_PREFIX "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
  configure_file(${PROJECT_SOURCE_DIR}/cmake/meshmark.pc.in ${CMAKE_CURRENT_BINARY_DIR}/meshmark.pc.in @ONLY)
  file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/meshmark.pc INPUT ${CMAKE_CURRENT_BINARY_DIR}/meshmark.pc.in)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/meshmark.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/meshmarkConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/meshmarkConfigVersion.cmake
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/meshmark)
endif()
