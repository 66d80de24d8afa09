# The DDS layer: typed publish/subscribe over Fast DDS (DCPS API), QoS from deploy/dds/mpog_qos.xml.
# Fast DDS is a PRIVATE dependency: only this directory's .cc files include it (the headers
# forward-declare the one Fast DDS type they name); the generated types come from mpog_idl.
if(NOT TARGET fastrtps)
  find_package(fastrtps REQUIRED GLOBAL)
endif()
# DDS Security's credential checks (OpenSSL; no Fast DDS): their own target, tested alone.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
mpog_library(mpog_dds_security SOURCES security.cc)
target_link_libraries(mpog_dds_security PRIVATE OpenSSL::Crypto)
# A DDS domain claimed per run on this host (flock + the domain's UDP ports; no Fast DDS).
mpog_library(mpog_dds_domain_claim SOURCES domain_claim.cc)
mpog_library(mpog_dds SOURCES participant.cc topic_core.cc discovery.cc raw_topic.cc handshakes.cc
  DEPS mpog_check mpog_dds_security mpog_runtime spdlog::spdlog)
target_link_libraries(mpog_dds PRIVATE fastrtps)
target_compile_definitions(mpog_dds PRIVATE
  MPOG_DDS_DEFAULT_PROFILES_FILE="${PROJECT_SOURCE_DIR}/deploy/dds/mpog_qos.xml")
