# The wire types: fastddsgen generates them into the build tree only.
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(ASE_IDL ${CMAKE_CURRENT_SOURCE_DIR}/ase.idl)
set(ASE_IDL_OUT ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(ASE_IDL_SOURCES
  ${ASE_IDL_OUT}/ase.cxx
  ${ASE_IDL_OUT}/asePubSubTypes.cxx
  ${ASE_IDL_OUT}/aseTypeObject.cxx)
add_custom_command(
  OUTPUT ${ASE_IDL_SOURCES} ${ASE_IDL_OUT}/ase.h ${ASE_IDL_OUT}/asePubSubTypes.h ${ASE_IDL_OUT}/aseTypeObject.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${ASE_IDL_OUT}
  COMMAND ${FASTDDSGEN} -replace -typeobject -d ${ASE_IDL_OUT} ${ASE_IDL}
  COMMAND ${CMAKE_COMMAND} -DFILE=${ASE_IDL_OUT}/aseTypeObject.cxx -P ${CMAKE_CURRENT_SOURCE_DIR}/register_once.cmake
  COMMAND ${CMAKE_COMMAND} -DFILE=${ASE_IDL_OUT}/ase.cxx -P ${CMAKE_CURRENT_SOURCE_DIR}/bounded_sequences.cmake
  DEPENDS ${ASE_IDL} ${CMAKE_CURRENT_SOURCE_DIR}/register_once.cmake ${CMAKE_CURRENT_SOURCE_DIR}/bounded_sequences.cmake
  COMMENT "fastddsgen ase.idl"
  VERBATIM)
add_library(ase_idl STATIC ${ASE_IDL_SOURCES})
target_include_directories(ase_idl PUBLIC ${ASE_IDL_OUT})
target_link_libraries(ase_idl PUBLIC fastrtps fastcdr)
target_compile_features(ase_idl PUBLIC cxx_std_17)
set_target_properties(ase_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
