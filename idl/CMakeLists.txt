# The topic types. fastddsgen turns each .idl into C++ at build time (and again only when the .idl
# changes); everything generated lands in ${CMAKE_BINARY_DIR}/idl_gen and is compiled into one
# library, mpog_idl. The generated code is not ours: it is built without mpog_warnings, and its
# directory is a SYSTEM include for consumers so its headers cannot fail their -Werror builds.
#
# Adding a topic type is one line at the end of this file:
#   mpog_idl(<Type> <file>.idl [DEPENDS <other>.idl ...])
# <Type> is the struct (mpog::msg::<Type> unless qualified). Besides fastddsgen's files
# (<file>.h/.cxx, <file>PubSubTypes.h/.cxx, <file>TypeObject.h/.cxx) it writes the binding
# <Type>Topic.h/.cxx (from topic_binding.*.in), which is what a publisher or subscriber includes
# (it also carries the type's name and its IDL text, the schema of a recording);
# call it once per topic type, also for several types from one file. DEPENDS lists the .idl files
# this one #includes, so that editing them regenerates it too.

# -typeobject adds <file>TypeObject.{h,cxx}, for tools that discover types at run time. Its cost: the
# default constructor of every generated type then registers the type object (a global lock and
# heap allocations), so create message objects outside real-time loops (copies are free).
option(MPOG_IDL_TYPEOBJECT "fastddsgen -typeobject: run-time type information for the topic types"
       ON)

# GLOBAL: the imported targets are needed wherever mpog_idl and mpog_dds are linked.
find_package(fastcdr REQUIRED GLOBAL)
find_package(fastrtps REQUIRED GLOBAL)
find_program(MPOG_FASTDDSGEN fastddsgen REQUIRED)

set(MPOG_IDL_GEN_DIR ${CMAKE_BINARY_DIR}/idl_gen)
file(MAKE_DIRECTORY ${MPOG_IDL_GEN_DIR})

add_library(mpog_idl STATIC)
target_include_directories(mpog_idl SYSTEM PUBLIC ${MPOG_IDL_GEN_DIR})
# The bindings include common/dds/topic_type.h (declarations only; no link dependency).
target_include_directories(mpog_idl PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mpog_idl PUBLIC fastcdr fastrtps)
set_target_properties(mpog_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)

# NO_WIRE_TYPEOBJECT: the type's writers and readers do not announce its type object and type
# information in discovery. Needed for types with sequences: Fast DDS 2.9.1 crashes (SIGSEGV in
# TypeObjectFactory::get_sequence_identifier, from PDP::check_and_notify_type_discovery) in any
# participant that discovers a remote endpoint announcing such a type object, even one that never
# uses the topic. Matching is by type name, as without -typeobject; the type object is still
# generated and registered in-process.
function(mpog_idl type idl)
  cmake_parse_arguments(ARG "NO_WIRE_TYPEOBJECT" "" "DEPENDS" ${ARGN})
  if(type MATCHES "::")
    set(qualified ${type})
    string(REGEX REPLACE "^.*::" "" name ${type})
  else()
    set(qualified mpog::msg::${type})
    set(name ${type})
  endif()
  get_filename_component(base ${idl} NAME_WE)
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/${idl})
  set(out ${MPOG_IDL_GEN_DIR})

  # fastddsgen once per file, however many topic types it holds.
  get_property(generated GLOBAL PROPERTY MPOG_IDL_GENERATED)
  if(NOT base IN_LIST generated)
    set(depends)
    foreach(dep IN LISTS ARG_DEPENDS)
      list(APPEND depends ${CMAKE_CURRENT_SOURCE_DIR}/${dep})
    endforeach()
    set(flags -replace -cs)
    set(suffixes "" PubSubTypes)
    if(MPOG_IDL_TYPEOBJECT)
      list(APPEND flags -typeobject)
      list(APPEND suffixes TypeObject)
    endif()
    set(files)
    foreach(suffix IN LISTS suffixes)
      list(APPEND files ${out}/${base}${suffix}.h ${out}/${base}${suffix}.cxx)
    endforeach()
    add_custom_command(
      OUTPUT ${files}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${out}
      COMMAND ${MPOG_FASTDDSGEN} ${flags} -I ${CMAKE_CURRENT_SOURCE_DIR} -d ${out} ${src}
      DEPENDS ${src} ${depends}
      COMMENT "fastddsgen ${idl}"
      VERBATIM)
    target_sources(mpog_idl PRIVATE ${files})
    set_property(GLOBAL APPEND PROPERTY MPOG_IDL_GENERATED ${base})
  endif()

  # The schema text for recordings: the included files first (in DEPENDS order), then this one,
  # without #include lines. Read at configure time: editing an .idl re-runs the configure step.
  set(MPOG_IDL_TEXT "")
  foreach(part IN LISTS ARG_DEPENDS ITEMS ${idl})
    file(READ ${CMAKE_CURRENT_SOURCE_DIR}/${part} text)
    string(REGEX REPLACE "#include[^\n]*\n" "" text "${text}")
    string(APPEND MPOG_IDL_TEXT "${text}")
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
                                           ${CMAKE_CURRENT_SOURCE_DIR}/${part})
  endforeach()
  set(MPOG_IDL_FILE ${idl})
  set(MPOG_IDL_BASE ${base})
  set(MPOG_IDL_NAME ${name})
  set(MPOG_IDL_TYPE ${qualified})
  if(ARG_NO_WIRE_TYPEOBJECT OR NOT MPOG_IDL_TYPEOBJECT)
    set(MPOG_IDL_WIRE_TYPEOBJECT 0)
  else()
    set(MPOG_IDL_WIRE_TYPEOBJECT 1)
  endif()
  configure_file(${CMAKE_CURRENT_FUNCTION_LIST_DIR}/topic_binding.h.in ${out}/${name}Topic.h @ONLY)
  configure_file(${CMAKE_CURRENT_FUNCTION_LIST_DIR}/topic_binding.cxx.in ${out}/${name}Topic.cxx
                 @ONLY)
  target_sources(mpog_idl PRIVATE ${out}/${name}Topic.cxx)
endfunction()

# VehicleState too: a participant with a listener (mpog-monitor's discovery, common/dds/discovery.h)
# makes Fast DDS 2.9.1 build a dynamic type from every type object it discovers, and for this keyed
# type that intermittently crashes (SIGSEGV in DynamicType::get_all_members from
# TypeObjectFactory::get_key_from_hash, PDP::check_and_notify_type_discovery; about 1 monitor run
# in 15 against the full stack). Announcing no type object at all avoids that code path.
mpog_idl(VehicleState VehicleState.idl NO_WIRE_TYPEOBJECT)
# LoopStats is not a topic of its own (it is a field of every service's output), but its code is
# generated once here for the files that include it.
mpog_idl(LoopStats LoopStats.idl)
mpog_idl(GameModes GameModes.idl DEPENDS LoopStats.idl NO_WIRE_TYPEOBJECT)
mpog_idl(Belief Belief.idl DEPENDS LoopStats.idl NO_WIRE_TYPEOBJECT)
mpog_idl(EgoPlan EgoPlan.idl DEPENDS LoopStats.idl NO_WIRE_TYPEOBJECT)
mpog_idl(TrackerStatus TrackerStatus.idl DEPENDS LoopStats.idl NO_WIRE_TYPEOBJECT)

# The DDS edge: the topic types from / to the nodes' core messages (nodes/types.h), field for
# field, with the bounds tied to common/limits.h at compile time. Used by every process that
# speaks DDS (the services, mpog-plant); the nodes themselves never see a generated type.
mpog_library(mpog_idl_convert SOURCES convert.cc DEPS mpog_idl mpog_node_types)
