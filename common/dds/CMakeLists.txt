# The DDS layer: typed publish/subscribe over Fast DDS (DCPS API), QoS from deploy/dds/mpog_qos.xml.
# Fast DDS is a PRIVATE dependency: only this directory's .cc files include it (the headers
# forward-declare the one Fast DDS type they name); the generated types come from mpog_idl.
if(NOT TARGET fastrtps)
  find_package(fastrtps REQUIRED GLOBAL)
endif()
mpog_library(mpog_dds SOURCES participant.cc topic_core.cc discovery.cc raw_topic.cc DEPS mpog_check)
target_link_libraries(mpog_dds PRIVATE fastrtps)
target_compile_definitions(mpog_dds PRIVATE
  MPOG_DDS_DEFAULT_PROFILES_FILE="${PROJECT_SOURCE_DIR}/deploy/dds/mpog_qos.xml")
