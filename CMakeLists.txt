cmake_minimum_required(VERSION 3.22)
# C is enabled because PCL's CMake files (perception/registration) pull in VTK's MPI checks.
project(stablegrasp VERSION 0.2.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Never -march=native: Debian's PCL assumes 16-byte Eigen alignment (ARCHITECTURE.md).

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

option(STABLEGRASP_BUILD_TESTS "Build GoogleTest tests" ON)
option(STABLEGRASP_BUILD_BENCHMARKS "Build Google Benchmark programs" ON)
# AddressSanitizer + UndefinedBehaviorSanitizer for every target of ours (scripts/test.sh builds
# this into build-asan and runs the suite again; README "Sanitizers").
option(STABLEGRASP_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(STABLEGRASP_SANITIZE)
  # Eigen turns its own aligned allocation on under ASan (__SANITIZE_ADDRESS__), while Debian's
  # PCL was built with plain malloc: an Eigen vector PCL frees that our code allocated is then a
  # "bad-free". glibc's and ASan's malloc both align to 16 bytes, so keep plain malloc.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -DEIGEN_MALLOC_ALREADY_ALIGNED=1
                      -UNDEBUG)
  add_link_options(-fsanitize=address,undefined)
endif()

# libFuzzer targets for the readers of outside input (tests/fuzz, scripts/fuzz.sh): clang only;
# everything is compiled with coverage (fuzzer-no-link) and ASan + UBSan. Both checked builds keep
# assert() on (-UNDEBUG): nlohmann::json's and Eigen's assertions then stop at a misuse (a const
# operator[] with a missing key) that would otherwise be a heap read only sometimes caught.
option(STABLEGRASP_FUZZ "Build the libFuzzer targets (clang)" OFF)
if(STABLEGRASP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "STABLEGRASP_FUZZ needs clang: -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -DEIGEN_MALLOC_ALREADY_ALIGNED=1
                      -UNDEBUG)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(assimp REQUIRED)
find_package(Qhull REQUIRED)
find_package(embree 3 REQUIRED)
find_package(apriltag REQUIRED)
# PCL's CMake files pull in VTK's, whose MPI checks need C and a prior MPI lookup (ARCHITECTURE.md).
find_package(MPI COMPONENTS C QUIET)
find_package(PCL 1.12 REQUIRED COMPONENTS common search kdtree sample_consensus segmentation features
             filters registration)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
# Debian splits OpenCV into per-module -dev packages; only the meta package ships OpenCVConfig.cmake
# (and pulls in VTK), so find the modules we use directly.
find_path(OpenCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(module core imgproc imgcodecs calib3d)
  find_library(OpenCV_${module}_LIBRARY opencv_${module} REQUIRED)
  add_library(opencv::${module} UNKNOWN IMPORTED)
  set_target_properties(opencv::${module} PROPERTIES IMPORTED_LOCATION ${OpenCV_${module}_LIBRARY}
                                                     INTERFACE_INCLUDE_DIRECTORIES ${OpenCV_INCLUDE_DIR})
endforeach()
find_path(GLPK_INCLUDE_DIR glpk.h REQUIRED)
find_library(GLPK_LIBRARY glpk REQUIRED)
add_library(glpk_imported UNKNOWN IMPORTED)
set_target_properties(glpk_imported PROPERTIES IMPORTED_LOCATION ${GLPK_LIBRARY}
                                               INTERFACE_INCLUDE_DIRECTORIES ${GLPK_INCLUDE_DIR})

# Warnings for our own targets only.
function(stablegrasp_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
endfunction()

# One static library per top-level folder; folder = library = namespace.
function(stablegrasp_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  add_library(stablegrasp::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  stablegrasp_warnings(${name})
endfunction()

add_subdirectory(core)
add_subdirectory(geometry)
add_subdirectory(datasets)
add_subdirectory(simulation)
add_subdirectory(perception)
add_subdirectory(registration)
add_subdirectory(grasp)
add_subdirectory(evaluation)
add_subdirectory(pipeline)

if(STABLEGRASP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(STABLEGRASP_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
# Local experiments (git-ignored): scratch/CMakeLists.txt may add programs against the libraries.
if(EXISTS ${PROJECT_SOURCE_DIR}/scratch/CMakeLists.txt)
  add_subdirectory(scratch)
endif()

# Libraries that must not use another (`forbidden`): neither by linking it nor by including its
# headers. Either fails the configure step. The inference libraries never use the simulator
# (simulation/: products, scene composer, sensor noise) nor the evaluation (evaluation/: it reads
# the ground truth); the evaluation does not use the simulator either.
function(stablegrasp_not_using forbidden)
  foreach(lib ${ARGN})
    set(queue ${lib})
    set(seen "")
    while(queue)
      list(POP_FRONT queue t)
      if(t IN_LIST seen OR NOT TARGET ${t})
        continue()
      endif()
      list(APPEND seen ${t})
      get_target_property(aliased ${t} ALIASED_TARGET)
      if(aliased)
        list(APPEND queue ${aliased})
        continue()
      endif()
      if(t STREQUAL "${forbidden}")
        message(FATAL_ERROR "${lib} links ${forbidden} (stablegrasp::${forbidden})")
      endif()
      foreach(property LINK_LIBRARIES INTERFACE_LINK_LIBRARIES)
        get_target_property(deps ${t} ${property})
        if(deps)
          list(APPEND queue ${deps})
        endif()
      endforeach()
    endwhile()
    file(GLOB_RECURSE sources ${PROJECT_SOURCE_DIR}/${lib}/*.h ${PROJECT_SOURCE_DIR}/${lib}/*.cc)
    foreach(source ${sources})
      file(STRINGS ${source} includes REGEX "#include \"${forbidden}/")
      if(includes)
        message(FATAL_ERROR "${source} includes ${forbidden}/: ${includes}")
      endif()
    endforeach()
  endforeach()
endfunction()
stablegrasp_not_using(simulation core geometry datasets perception registration grasp evaluation)
stablegrasp_not_using(evaluation core geometry datasets perception registration grasp)
