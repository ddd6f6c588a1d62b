# Tests mirror src/: tests/<module>/ holds the tests of src/fleetpick/<module>/.
foreach(module core geometry warehouse routing orders store dwell site controller sim report server live apps web vda5050 master)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
