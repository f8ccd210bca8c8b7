# The layers, checked on the includes: each folder may include only itself
# and the folders listed for it, so that a lower part never reaches up to a
# higher one (pipeline/ knows no DDS, HTTP or server; net/ no pipeline).
#   cmake -DSOURCE_DIR=<repo> -P tests/check_layers.cmake
# Fails naming the file, the line's include and what that folder may use.
cmake_minimum_required(VERSION 3.20)

# folder | the folders it may include besides itself (a folder covers its subfolders)
set(layers
  "pipeline/common|"
  "pipeline/scene|pipeline/common"
  "pipeline/motion|pipeline/common"
  "pipeline/detect|pipeline/common"
  "pipeline/mask|pipeline/common"
  "pipeline/track|pipeline/common pipeline/motion pipeline/detect"
  "pipeline/live/sources|pipeline/common pipeline/scene"
  "pipeline/live|pipeline/common pipeline/scene pipeline/motion pipeline/detect pipeline/mask pipeline/track"
  "pipeline/eval|pipeline"
  "net|"
  "web|net pipeline/common"
  "client|net pipeline/eval pipeline/common"
  "server|net pipeline"
  "tools|net web pipeline")

function(covers prefix folder out)
  string(FIND "${folder}/" "${prefix}/" at)
  if(at EQUAL 0)
    set(${out} TRUE PARENT_SCOPE)
  else()
    set(${out} FALSE PARENT_SCOPE)
  endif()
endfunction()

# The most specific layer a folder belongs to (pipeline/live/sources before
# pipeline/live).
function(layer_of folder out_name out_allowed)
  set(best "")
  set(best_allowed "")
  foreach(entry IN LISTS layers)
    string(REPLACE "|" ";" parts "${entry}")
    list(GET parts 0 name)
    list(LENGTH parts count)
    set(allowed "")
    if(count GREATER 1)
      list(GET parts 1 allowed)
    endif()
    covers("${name}" "${folder}" inside)
    string(LENGTH "${name}" len)
    string(LENGTH "${best}" best_len)
    if(inside AND len GREATER best_len)
      set(best "${name}")
      set(best_allowed "${allowed}")
    endif()
  endforeach()
  set(${out_name} "${best}" PARENT_SCOPE)
  set(${out_allowed} "${best_allowed}" PARENT_SCOPE)
endfunction()

set(violations 0)
set(checked 0)
foreach(top pipeline net web server client tools)
  file(GLOB_RECURSE sources RELATIVE "${SOURCE_DIR}" "${SOURCE_DIR}/${top}/*.h" "${SOURCE_DIR}/${top}/*.cpp")
  foreach(source IN LISTS sources)
    if(source MATCHES "/(tests|node_modules)/")
      continue()
    endif()
    get_filename_component(folder "${source}" DIRECTORY)
    layer_of("${folder}" layer allowed)
    if(layer STREQUAL "")
      message(SEND_ERROR "${source}: in no layer of tests/check_layers.cmake")
      math(EXPR violations "${violations} + 1")
      continue()
    endif()
    string(REPLACE " " ";" allowed "${allowed}")
    file(STRINGS "${SOURCE_DIR}/${source}" includes REGEX "^#include \"[a-z_]+/")
    foreach(line IN LISTS includes)
      string(REGEX REPLACE "^#include \"(.*)/[^/]+\"" "\\1" used "${line}")
      if(NOT IS_DIRECTORY "${SOURCE_DIR}/${used}")
        continue() # a library's own header (net's generated IDL, civetweb)
      endif()
      math(EXPR checked "${checked} + 1")
      set(ok FALSE)
      foreach(prefix IN LISTS layer allowed)
        covers("${prefix}" "${used}" inside)
        if(inside)
          set(ok TRUE)
        endif()
      endforeach()
      if(NOT ok)
        string(REPLACE ";" ", " may "${layer};${allowed}")
        message(SEND_ERROR "${source}: ${line}: ${layer}/ may include only ${may}")
        math(EXPR violations "${violations} + 1")
      endif()
    endforeach()
  endforeach()
endforeach()
if(violations GREATER 0)
  message(FATAL_ERROR "${violations} includes reach a layer they may not")
endif()
message(STATUS "layers: ${checked} includes checked, each within its layer")
