cmake_minimum_required(VERSION 3.25)
project(meshfuse VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MESHFUSE_WERROR "Treat compiler warnings as errors" OFF)
set(MESHFUSE_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")
option(MESHFUSE_BUILD_TESTS "Build the tests" ON)
option(MESHFUSE_BUILD_TOOLS "Build tools and benchmarks" ON)
option(MESHFUSE_JEMALLOC "Link the programs with jemalloc, huge pages on (off with sanitizers)" ON)

add_library(meshfuse_warnings INTERFACE)
target_compile_options(meshfuse_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                                   -Wno-sign-conversion)
if(MESHFUSE_WERROR)
  target_compile_options(meshfuse_warnings INTERFACE -Werror)
endif()
if(MESHFUSE_SANITIZE)
  add_compile_options(-fsanitize=${MESHFUSE_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${MESHFUSE_SANITIZE})
endif()

# meshfuse_allocator: what the programs (client and tools) link for their malloc. jemalloc with
# transparent huge pages (core/meshfuse/common/jemalloc_conf.cpp says why); glibc's malloc under
# the sanitizers, which bring their own. The unit tests keep glibc's: some count heap bytes with
# malloc_usable_size, which jemalloc rounds up to its size classes. The command-line tests run
# the programs, so they run jemalloc.
add_library(meshfuse_allocator INTERFACE)
if(MESHFUSE_JEMALLOC AND NOT MESHFUSE_SANITIZE)
  find_library(JEMALLOC_LIBRARY NAMES jemalloc)
  if(NOT JEMALLOC_LIBRARY)
    message(FATAL_ERROR "jemalloc not found: install libjemalloc-dev (scripts/install-deps.sh) "
                        "or configure with -DMESHFUSE_JEMALLOC=OFF")
  endif()
  target_sources(meshfuse_allocator INTERFACE
                 ${CMAKE_CURRENT_SOURCE_DIR}/core/meshfuse/common/jemalloc_conf.cpp)
  target_link_libraries(meshfuse_allocator INTERFACE ${JEMALLOC_LIBRARY})
  message(STATUS "meshfuse: programs use jemalloc (${JEMALLOC_LIBRARY})")
endif()

find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

add_subdirectory(core)
add_subdirectory(client)
if(MESHFUSE_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(MESHFUSE_BUILD_TESTS AND NOT MESHFUSE_BUILD_TOOLS)
  message(FATAL_ERROR "tests need MESHFUSE_BUILD_TOOLS (fixtures live in tools/experiments)")
endif()
if(MESHFUSE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
